"""The converged planner (``plan_solver = "converged"``): the same fixed point as Jacobi sweeps
run long enough, exact shortest paths on the MDP's rewards, a value for every cell whatever
its distance, and the same answer twice."""

from __future__ import annotations

from collections import deque

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.errors import ConfigError
from uavnav.learn.bank import map_bank
from uavnav.learn.card import learner_card
from uavnav.learn.config import LearnerConfig, train_config
from uavnav.learn.fixed_point import border_mask
from uavnav.learn.initial_state import seed_keys
from uavnav.learn.planner import PlannerParams, PlanSpec, mdp_params, q_map, value_iteration
from uavnav.learn.rollout import greedy_rollouts
from uavnav.learn.train import make_train
from uavnav.maps.detours import detour
from uavnav.mdp.core import MDPConfig


def _converged(spec: PlanSpec, rounds: int = 200) -> PlanSpec:
    return spec._replace(solver="converged", iterations=rounds)


def _random_case(seed: int, shape: tuple[int, int, int], kernel: int, channels: int):
    """A random map, goal and planner parameters of the size a trained planner has (rewards
    of up to ±1.2 units, continuation logits either side of 0)."""
    rng = np.random.default_rng(seed)
    occ = rng.random(shape) < 0.25
    goal = tuple(int(rng.integers(n)) for n in shape)
    occ[goal] = False
    params = PlannerParams(
        jnp.asarray(rng.normal(0.0, 0.4, (kernel, kernel, kernel, channels, 2)), jnp.float32),
        jnp.asarray([rng.normal(0.0, 0.05), rng.normal(0.2, 0.2)], jnp.float32),
        jnp.float32(rng.normal(-0.01, 0.01)),
    )
    unknown = jnp.asarray(rng.random(shape) < 0.3) if channels == 4 else None
    return params, jnp.asarray(occ), jnp.asarray(goal, jnp.int32), unknown


@pytest.mark.parametrize(
    ("seed", "kernel", "channels", "stays"),
    [(0, 1, 3, True), (1, 1, 3, False), (2, 3, 3, True), (3, 3, 4, False), (4, 1, 4, True)],
)
def test_converged_equals_jacobi_sweeps_run_to_their_fixed_point(seed, kernel, channels, stays):
    """Random maps and parameters, off-grid moves staying or ending, kernels 1 and 3, the
    belief's unknown channel: Q of every cell and move matches 4000 Jacobi sweeps (γ^4000 ≈ 0
    at γ = 0.99, more sweeps than any path is long), to float32 rounding."""
    params, occ, goal, unknown = _random_case(seed, (7, 6, 5), kernel, channels)
    sweeps = PlanSpec(gamma=0.99, iterations=4000, stays=stays, unit=100.0)
    want = np.asarray(q_map(params, occ, goal, sweeps, unknown))
    got = np.asarray(q_map(params, occ, goal, _converged(sweeps), unknown))
    assert np.isfinite(got).all()
    np.testing.assert_allclose(got, want, atol=1e-2, rtol=1e-5)  # float32 at values ~10⁴


def _bfs_moves(occ: np.ndarray, goal: tuple[int, int, int]) -> np.ndarray:
    """Moves from each free cell to the goal through free cells (−1: none)."""
    dist = np.full(occ.shape, -1)
    dist[goal] = 0
    todo = deque([goal])
    while todo:
        cell = todo.popleft()
        for axis in range(3):
            for step in (1, -1):
                n = list(cell)
                n[axis] += step
                n = tuple(n)
                inside = all(0 <= n[i] < occ.shape[i] for i in range(3))
                if inside and not occ[n] and dist[n] < 0:
                    dist[n] = dist[cell] + 1
                    todo.append(n)
    return dist


def test_on_the_mdp_rewards_the_values_are_the_shortest_paths_returns() -> None:
    """Analytic: with the MDP's rewards a free cell d moves from the goal (BFS) is worth
    −Σ_{t<d−1} γ^t + γ^(d−1)·100, whatever d; the map's longest path is far beyond a cap of
    rounds that would be too few sweeps."""
    rng = np.random.default_rng(5)
    occ = rng.random((14, 12, 6)) < 0.3
    goal = (0, 0, 0)
    occ[goal] = False
    dist = _bfs_moves(occ, goal)
    assert dist.max() > 20  # more moves than the rounds below
    spec = PlanSpec(gamma=0.99, iterations=20, stays=True, unit=100.0, solver="converged")
    value = np.asarray(
        value_iteration(mdp_params(MDPConfig()), jnp.asarray(occ), jnp.asarray(goal), spec)
    )
    d = dist[dist > 0]
    want = -(1 - 0.99 ** (d - 1)) / (1 - 0.99) + 0.99 ** (d - 1) * 100.0
    np.testing.assert_allclose(value[dist > 0], want, atol=2e-3, rtol=0)


def test_a_cell_beyond_the_sweeps_gets_its_value() -> None:
    """A corridor 60 cells long, 10 sweeps: the sweeps leave the far end at its stay-or-step
    value ≥ −10 (no news of the goal); the converged plan gives it the goal's discounted
    return, and its greedy move is towards the goal."""
    occ = jnp.zeros((60, 1, 1), bool)
    goal = jnp.asarray((0, 0, 0), jnp.int32)
    params = mdp_params(MDPConfig())
    sweeps = PlanSpec(gamma=0.99, iterations=10, stays=True, unit=100.0)
    far_sweeps = float(value_iteration(params, occ, goal, sweeps)[59, 0, 0])
    converged = _converged(sweeps, rounds=10)
    far = float(value_iteration(params, occ, goal, converged)[59, 0, 0])
    assert far_sweeps >= -10.0
    assert far == pytest.approx(-(1 - 0.99**58) / 0.01 + 0.99**58 * 100.0, abs=1e-3)
    q = q_map(params, occ, goal, converged)[59, 0, 0]
    assert int(jnp.argmax(q)) == 1  # MOVES[1] is −row: towards the goal


def test_the_converged_plan_is_deterministic() -> None:
    """The same program gives the same bits; compiled whole or op by op, the same values to
    float32 rounding (XLA fuses differently)."""
    params, occ, goal, unknown = _random_case(7, (9, 8, 5), 3, 4)
    spec = _converged(PlanSpec(gamma=0.95, iterations=50, stays=True, unit=100.0))
    plan = jax.jit(lambda: q_map(params, occ, goal, spec, unknown))
    first = np.asarray(plan())
    assert first.tobytes() == np.asarray(plan()).tobytes()
    eager = np.asarray(q_map(params, occ, goal, spec, unknown))
    assert eager.tobytes() == np.asarray(q_map(params, occ, goal, spec, unknown)).tobytes()
    np.testing.assert_allclose(first, eager, rtol=1e-5, atol=1e-3)


def test_border_mask_marks_the_cells_with_a_move_off_the_grid() -> None:
    mask = np.asarray(border_mask((4, 3, 1)))
    assert mask.all()  # one layer in altitude: every cell can leave up and down
    inner = np.asarray(border_mask((4, 5, 3)))
    assert inner.sum() == 4 * 5 * 3 - 2 * 3 * 1 and not inner[1:3, 1:4, 1].any()


def test_the_config_and_card_name_the_solver() -> None:
    with pytest.raises(ConfigError, match="plan_solver"):
        LearnerConfig(network="planner", plan_solver="exact")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="plan_tolerance"):
        LearnerConfig(network="planner", plan_tolerance=0.0)
    cfg = train_config("proposed-plus", overrides=["learner.plan_solver=converged"])
    card = learner_card(cfg, (20, 20, 5))
    assert "fixed point" in card.network and "at most 64 rounds" in card.network
    assert any("fixed point" in s for s in card.built_in)


def test_training_and_greedy_rollouts_run_with_the_converged_solver() -> None:
    """The converged solver inside the training loop (value maps at target copies, under vmap
    over maps) and in the greedy roll-out: a short run on two small maps trains, and its value
    maps are finite everywhere (no cell left at the NO_MOVE start)."""
    cfg = train_config(
        "proposed-plus",
        episodes=6,
        seeds=(0,),
        overrides=["learner.plan_solver=converged", "mdp.max_steps=20"],
    )
    grids = [detour(), detour().replace(start=(0, 0, 0))]
    bank = map_bank(grids)
    state = make_train(cfg, bank).train(seed_keys(cfg.seeds))
    assert np.isfinite(np.asarray(state.value_maps)).all()
    assert np.asarray(state.value_maps).min() > -1e4
    batch = greedy_rollouts(state.params, bank, cfg, delta=0.0)
    assert batch.outcome.shape == (1, 2)
