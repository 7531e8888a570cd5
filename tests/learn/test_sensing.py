"""Learners on a map seen through a sensor: the config's refusals, a tie-break that reads only
the belief, the compiled greedy roll-out against the navigate loop, and a learner that learns."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.errors import ConfigError
from uavnav.jobs.navigate import NavigateConfig, World
from uavnav.jobs.train_run import evaluate_seeds
from uavnav.learn.bank import map_bank
from uavnav.learn.config import train_config
from uavnav.learn.initial_state import seed_keys
from uavnav.learn.sensing import LearnedNavigator, believed_geometry, sensing_rollouts
from uavnav.learn.state import policy_params
from uavnav.learn.train import make_train
from uavnav.maps.grid import GridMap
from uavnav.mdp.core import OUTCOME_NAMES, env_params

SENSE = ["sensor.kind=lidar", "observation.kind=belief_patch"]


def test_the_config_refuses_what_would_leak_or_cannot_see() -> None:
    with pytest.raises(ConfigError, match="would leak it"):
        train_config("proposed", overrides=["sensor.kind=lidar"])
    with pytest.raises(ConfigError, match="set a sensor"):
        train_config("proposed", overrides=["observation.kind=belief_patch"])
    cfg = train_config("proposed-plus-no-planner", overrides=SENSE)
    assert cfg.sensor.kind == "lidar" and cfg.learner.exploring_starts


def test_the_tie_break_reads_the_belief_not_the_true_map() -> None:
    believed = np.zeros((3, 3, 3), bool)
    believed[1, 2, 1] = True  # believed occupied: +col
    valid, distance = believed_geometry(
        jnp.asarray(believed), jnp.array([1, 1, 1]), jnp.array([2, 1, 1])
    )
    # +row, −row, +col, −col, +alt, −alt: only +col is believed blocked; nothing is off the grid
    assert np.asarray(valid).tolist() == [True, True, False, True, True, True]
    assert float(distance[0]) == 0.0
    edge_valid, _ = believed_geometry(
        jnp.asarray(believed), jnp.array([0, 0, 0]), jnp.array([2, 1, 1])
    )
    assert np.asarray(edge_valid).tolist() == [True, False, True, False, True, False]


def _corridor() -> GridMap:
    occ = np.ones((7, 3, 3), bool)
    occ[:, 1, 1] = False  # a straight tunnel, 7 cells long
    return GridMap(occ, start=(0, 1, 1), goal=(6, 1, 1), name="corridor")


def test_the_compiled_roll_out_is_the_navigate_loop() -> None:
    """The same (untrained) network flies the same noisy map twice: in eval.json's compiled
    roll-out and as ``navigate --policy RUN``'s navigator; the two must agree move for move."""
    occ = np.zeros((6, 5, 3), bool)
    occ[3, 1:4, :] = True
    grid = GridMap(occ, start=(0, 2, 1), goal=(5, 2, 1), name="wall")
    cfg = train_config(
        "proposed", overrides=[*SENSE, "sensor.range_noise=0.05", "mdp.max_steps=30"], seeds=(0, 1)
    )
    state = make_train(cfg, map_bank(grid)).init(seed_keys(cfg.seeds))
    params = policy_params(state)
    keys = jnp.stack([jax.random.PRNGKey(7), jax.random.PRNGKey(8)])
    batch = sensing_rollouts(params, env_params(grid), cfg, keys)
    nav_cfg = NavigateConfig(sensor=cfg.sensor, belief=cfg.belief, mdp=cfg.mdp, seeds=(7, 8))
    world = World(grid, nav_cfg)
    for i, seed in enumerate((7, 8)):
        one = jax.tree.map(lambda x, i=i: x[i], params)
        episode, _ = world.run(LearnedNavigator(one, cfg, "x"), seed, 10, None)
        steps = int(batch.steps[i])
        assert episode.path == np.asarray(batch.paths[i, : steps + 1]).tolist()
        outcome = OUTCOME_NAMES[int(batch.outcome[i])]
        assert episode.outcome == outcome


@pytest.mark.slow
def test_a_learner_with_a_lidar_learns_a_corridor() -> None:
    grid = _corridor()
    cfg = train_config(
        "proposed", overrides=[*SENSE, "mdp.max_steps=30"], episodes=300, seeds=(0, 1)
    )
    state = make_train(cfg, map_bank(grid), grid.cell_size).train(seed_keys(cfg.seeds))
    evaluation = evaluate_seeds(cfg, state, grid)
    assert evaluation.sensor is not None and evaluation.sensor["kind"] == "lidar"
    for seed in evaluation.seeds:
        assert seed.success and seed.steps == 6, seed
