"""proposed-plus: its switches stay off in the paper's presets, bad combinations are refused,
exploring starts begin on free cells only, and (slow) it learns the detour preset."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.errors import ConfigError
from uavnav.jobs.train_run import train_run
from uavnav.learn.bank import free_starts, map_bank
from uavnav.learn.config import (
    ABLATIONS,
    OFF_SWITCHES,
    PAPER_VARIANTS,
    PLUS_SWITCHES,
    VARIANTS,
    LearnerConfig,
    train_config,
)
from uavnav.learn.initial_state import seed_keys
from uavnav.learn.train import make_train
from uavnav.maps.presets import preset
from uavnav.plan.astar import astar

from .tiny import TINY_OVERRIDES, pillar_grid


@pytest.mark.parametrize("variant", PAPER_VARIANTS)
def test_new_switches_are_off_in_the_paper_presets(variant: str) -> None:
    learner = train_config(variant).learner
    for switch in (*PLUS_SWITCHES, *OFF_SWITCHES):
        assert getattr(learner, switch) is False, (variant, switch)
    assert learner.network == "mlp"
    assert all(getattr(LearnerConfig(), s) is False for s in PLUS_SWITCHES)
    plus = train_config("proposed-plus").learner
    assert not any(getattr(plus, s) for s in OFF_SWITCHES)


def test_proposed_plus_is_proposed_plus_its_switches_with_a_small_delta() -> None:
    plus = train_config("proposed-plus").learner
    for key, value in VARIANTS["proposed"].items():
        assert getattr(plus, key) == value, key
    assert all(getattr(plus, s) for s in PLUS_SWITCHES)
    assert plus.tiebreak_delta <= 1.0  # one step's cost: Q-values decide, not the rule
    assert plus.network == "planner"
    ablated = train_config("proposed-plus-no-planner").learner
    assert ablated.network == "mlp" and "proposed-plus-no-planner" in ABLATIONS
    assert {k: v for k, v in vars(plus).items() if k != "network"} == {
        k: v for k, v in vars(ablated).items() if k != "network"
    }
    for switch in PLUS_SWITCHES:
        name = f"proposed-plus-no-{switch.replace('_', '-')}"
        assert name in ABLATIONS
        ablated = train_config(name).learner
        assert getattr(ablated, switch) is False
        others = {k: v for k, v in vars(plus).items() if k != switch}
        assert others == {k: v for k, v in vars(ablated).items() if k != switch}


@pytest.mark.parametrize(
    ("fields", "names"),
    [
        ({"goal_emphasis": True, "replay": "uniform"}, ("goal_emphasis", "replay")),
        ({"goal_emphasis": True, "replay": "none"}, ("goal_emphasis", "replay")),
        ({"exploring_start_prob": 1.5}, ("exploring_start_prob",)),
        ({"count_bonus_scale": -1.0}, ("count_bonus_scale",)),
    ],
)
def test_bad_switch_combinations_raise_by_name(fields: dict, names: tuple[str, ...]) -> None:
    with pytest.raises(ConfigError) as err:
        LearnerConfig(**fields)
    for name in names:
        assert f"learner.{name}" in str(err.value)


def test_free_starts_exclude_obstacles_and_goal() -> None:
    grid = pillar_grid()
    cells, counts = free_starts(map_bank(grid))
    assert int(counts[0]) == grid.n_free - 1
    listed = {tuple(int(v) for v in c) for c in np.asarray(cells[0])}
    assert grid.goal not in listed
    assert not any(grid.occupancy[c] for c in listed)


@pytest.mark.slow
def test_exploring_starts_begin_on_free_cells_and_evaluation_at_the_start() -> None:
    grid = pillar_grid()
    cfg = train_config(
        "proposed-plus",
        overrides=[*TINY_OVERRIDES, "learner.exploring_start_prob=0.7"],
        episodes=40,
        seeds=[0, 1],
    )
    trainer = make_train(cfg, map_bank(grid))
    state = trainer.init(seed_keys(cfg.seeds))
    starts: list[tuple[int, int, int]] = []
    for _ in range(300):
        state = jax.block_until_ready(trainer.advance(state, jnp.int32(1)))
        fresh = np.asarray(state.env.time) == 0
        starts += [tuple(int(v) for v in p) for p in np.asarray(state.env.position)[fresh]]
    assert len(starts) > 20
    assert not any(grid.occupancy[c] for c in starts)
    assert grid.goal not in starts
    assert grid.start in starts and len(set(starts)) > 5  # the map's start and elsewhere
    out = train_run(grid, cfg, None, progress=False)
    for seed in out.evaluation.seeds:
        assert tuple(seed.path[0]) == grid.start


@pytest.mark.slow
def test_proposed_plus_learns_the_detour_preset() -> None:
    """Three seeds, the full 2000 episodes: most reach the goal within 1.1× A*."""
    grid = preset("detour")
    cfg = train_config("proposed-plus", episodes=2000, seeds=[0, 1, 2])
    out = train_run(grid, cfg, None, progress=False)
    optimum = astar(grid).steps
    good = [s.success and s.steps <= 1.1 * optimum for s in out.evaluation.seeds]
    assert sum(good) >= 2, out.evaluation.seeds


#: proposed-plus v3 (the MLP with every switch of its time on), where the mechanics of the
#: switches below were first checked; pinned here so later presets do not move these tests.
V3 = (
    "learner.network=mlp",
    "learner.tiebreak_delta=1",
    "learner.fourier_features=true",
    "learner.fourier_octaves=4",
    "learner.double_q=true",
    "learner.bounded_targets=true",
    "learner.optimistic_init=true",
    "learner.average_policy=true",
)


def _tiny_run(*extra: str) -> object:
    """proposed-plus v3 on a tiny map (these tests check the switches' mechanics on the MLP)."""
    overrides = [*TINY_OVERRIDES, *V3, *extra]
    cfg = train_config("proposed-plus", overrides=overrides, episodes=25, seeds=[0, 1])
    return train_run(pillar_grid(), cfg, None, progress=False)


@pytest.mark.slow
def test_policy_average_follows_the_online_weights_without_changing_them() -> None:
    plain = _tiny_run("learner.average_policy=false")
    averaged = _tiny_run("learner.average_policy=true", "learner.average_rate=0.5")
    assert plain.state.average_params is None
    # The average only watches: the online network learns exactly as without it.
    for a, b in zip(
        jax.tree.leaves(plain.state.params), jax.tree.leaves(averaged.state.params), strict=True
    ):
        np.testing.assert_array_equal(a, b)
    # It is not the online network, and it has moved from the initial weights towards it.
    init = make_train(averaged.config, map_bank(pillar_grid())).init(seed_keys([0, 1])).params
    online = jax.tree.leaves(averaged.state.params)
    mean = jax.tree.leaves(averaged.state.average_params)
    start = jax.tree.leaves(init)
    gap_online = sum(float(jnp.sum((m - o) ** 2)) for m, o in zip(mean, online, strict=True))
    gap_start = sum(float(jnp.sum((m - s) ** 2)) for m, s in zip(mean, start, strict=True))
    far = sum(float(jnp.sum((o - s) ** 2)) for o, s in zip(online, start, strict=True))
    assert 0 < gap_online < far and gap_start < far


@pytest.mark.slow
def test_bounded_targets_keep_every_value_within_what_the_mdp_pays() -> None:
    """A learning rate that makes unbounded targets overshoot: the bounded run's mean max-Q
    never leaves [−100, 100] by more than the network's own error on one update."""
    loud = ("learner.learning_rate=0.01", "learner.target_update=5")
    free = _tiny_run(*loud, "learner.bounded_targets=false")
    bounded = _tiny_run(*loud, "learner.bounded_targets=true")
    q_free = np.asarray(free.state.metrics.mean_q)
    q_bounded = np.asarray(bounded.state.metrics.mean_q)
    assert np.nanmax(np.abs(q_free)) > 150  # the premise: without bounds it blows up
    assert np.nanmax(np.abs(q_bounded)) < 130


@pytest.mark.slow
def test_optimistic_init_starts_the_output_biases_at_the_best_return() -> None:
    grid = pillar_grid()
    keys = seed_keys([0])
    plain = train_config(
        "proposed-plus",
        overrides=[*TINY_OVERRIDES, "learner.network=mlp", "learner.optimistic_init=false"],
        episodes=5,
        seeds=[0],
    )
    hopeful = train_config(
        "proposed-plus",
        overrides=[*TINY_OVERRIDES, "learner.network=mlp", "learner.optimistic_init=true"],
        episodes=5,
        seeds=[0],
    )
    a = make_train(plain, map_bank(grid)).init(keys).params
    b = make_train(hopeful, map_bank(grid)).init(keys).params
    np.testing.assert_array_equal(a[-1].b, 0.0)
    np.testing.assert_array_equal(b[-1].b, 100.0)  # the goal's +100: the paper's best return
    for x, y in zip(jax.tree.leaves(a[:-1]), jax.tree.leaves(b[:-1]), strict=True):
        np.testing.assert_array_equal(x, y)  # the same weights otherwise
    np.testing.assert_array_equal(a[-1].w, b[-1].w)
