"""The value-iteration network: exact planning with the MDP's own rewards, one Q two ways, and
the config it refuses."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.errors import ConfigError
from uavnav.learn.bank import map_bank
from uavnav.learn.config import LearnerConfig, train_config
from uavnav.learn.planner import (
    PlannerParams,
    PlanSpec,
    init_planner,
    mdp_params,
    q_lookup,
    q_map,
    value_iteration,
)
from uavnav.learn.rollout import greedy_rollouts
from uavnav.maps.detours import detour, detour_family
from uavnav.maps.generate import RandomMapConfig, generate
from uavnav.maps.presets import preset
from uavnav.mdp import core
from uavnav.mdp.core import MDPConfig
from uavnav.plan.astar import astar

SPEC = PlanSpec(gamma=0.99, iterations=80, stays=True, unit=100.0)


def mdp_rewards() -> PlannerParams:
    """The MDP's own rewards in planner units: a free cell −1, an obstacle −100, the goal +100;
    the episode ends (κ ≈ 0) at obstacles and the goal and goes on (κ ≈ 1) elsewhere."""
    return mdp_params(MDPConfig())


def test_mdp_params_hold_the_default_rewards_in_planner_units() -> None:
    """Hand-worked: unit 100, so a step is −0.01, an obstacle −1 (−0.01 − 0.99), the goal +1."""
    p = mdp_params(MDPConfig())
    np.testing.assert_allclose(np.asarray(p.kernel[0, 0, 0]), [[-0.99, -4.0], [1.01, -4.0], [0, 0]])
    np.testing.assert_allclose(np.asarray(p.bias), [-0.01, 2.0])
    assert float(p.stay) == pytest.approx(-0.01)


@pytest.mark.parametrize("grid", [preset("paper"), detour(), *detour_family(0, per_kind=1)])
def test_with_the_mdp_rewards_the_greedy_path_is_as_short_as_astar(grid) -> None:
    """Known optimum: planning on the true rewards is shortest-path search, so the greedy
    roll-out of the network alone (argmax, δ 0) takes A*'s number of moves, detours included."""
    cfg = train_config("proposed", overrides=["learner.network=planner"])
    params = jax.tree.map(lambda x: x[None], mdp_rewards())
    batch = greedy_rollouts(params, map_bank(grid), cfg, delta=0.0)
    assert batch.outcome[0, 0] == core.OUTCOME_GOAL
    assert batch.steps[0, 0] == astar(grid).steps


def test_values_are_the_discounted_returns_of_the_shortest_path() -> None:
    """Analytic: d moves to the goal pay −1 (d − 1 times) then +100, so
    V = −Σ_{t<d−1} γ^t + γ^(d−1)·100 at a cell d moves away (d ≥ 1)."""
    grid = detour()
    value = np.asarray(
        value_iteration(mdp_rewards(), jnp.asarray(grid.occupancy), jnp.asarray(grid.goal), SPEC)
    )
    g = 0.99
    for cell in [grid.start, (10, 7, 1), (0, 0, 0)]:
        d = astar(grid.replace(start=cell)).steps
        want = -sum(g**t for t in range(d - 1)) + g ** (d - 1) * 100.0
        assert value[cell] == pytest.approx(want, rel=1e-4)


@pytest.mark.slow
@pytest.mark.parametrize("kernel", [1, 3])
def test_lookup_equals_the_whole_map_plan(kernel: int) -> None:
    """Two implementations of one Q: the full convolution + sweeps (roll-outs) and the six-patch
    look-up against a fixed value map (training)."""
    grid = generate(RandomMapConfig(shape=(8, 9, 4), density=0.3), 5)
    occ, goal = jnp.asarray(grid.occupancy), jnp.asarray(grid.goal, jnp.int32)
    key = jax.random.key(kernel)
    k1, k2 = jax.random.split(key)
    base = init_planner(kernel)
    params = base._replace(
        kernel=0.3 * jax.random.normal(k1, base.kernel.shape),
        bias=0.3 * jax.random.normal(k2, (2,)),
        stay=jnp.float32(-0.2),
    )
    for stays in (True, False):
        spec = SPEC._replace(iterations=20, stays=stays)
        full = np.asarray(q_map(params, occ, goal, spec))
        value = value_iteration(params, occ, goal, spec)
        for cell in [(0, 0, 0), (7, 8, 3), (3, 4, 1), tuple(grid.start)]:
            got = np.asarray(q_lookup(params, occ, goal, value, jnp.asarray(cell), spec))
            np.testing.assert_allclose(got, full[cell], rtol=1e-5, atol=1e-4)


def test_an_untrained_planner_knows_nothing() -> None:
    """All-zero start: every Q is 0, so nothing in the network favours the goal."""
    grid = detour()
    q = q_map(init_planner(1), jnp.asarray(grid.occupancy), jnp.asarray(grid.goal), SPEC)
    assert float(jnp.max(jnp.abs(q))) == 0.0


@pytest.mark.parametrize(
    ("field", "value", "why"),
    [
        ("tau", 0.5, "hard target copies"),
        ("optimistic_init", True, "output layer"),
        ("reward_shaping", True, "cell left"),
        ("fourier_features", True, "observation"),
    ],
)
def test_planner_refuses_switches_it_cannot_honour(field: str, value: object, why: str) -> None:
    with pytest.raises(ConfigError, match=f"learner.{field}.*planner.*{why}"):
        LearnerConfig(network="planner", **{field: value})


def test_plan_settings_are_checked() -> None:
    with pytest.raises(ConfigError, match="plan_kernel"):
        LearnerConfig(network="planner", plan_kernel=2)
    with pytest.raises(ConfigError, match="plan_iterations"):
        LearnerConfig(network="planner", plan_iterations=0)
    with pytest.raises(ConfigError, match="network"):
        LearnerConfig(network="cnn")  # type: ignore[arg-type]
