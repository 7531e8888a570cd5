"""The storing step: the learning reward, and the transition into the (prioritized) buffer."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.learn.act import act
from uavnav.learn.config import train_config
from uavnav.learn.dqn import shaping_potential
from uavnav.learn.store import store

from .tiny import TINY_OVERRIDES, constant_q, empty_grid, one_seed

# One step +row from the start (0, 0, 0) of the empty 4×4×3 map, goal (3, 3, 2).
PLUS_ROW = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
GREEDY = ["learner.epsilon_start=0.0", "learner.epsilon_end=0.0"]


def _stored(variant: str, active: bool):
    """The first step +row, stored (where ``active``) into a buffer whose largest priority is 7."""
    config = train_config(variant, overrides=[*TINY_OVERRIDES, *GREEDY])
    seed = one_seed(config, empty_grid())
    ts = seed.state
    ts = ts._replace(params=constant_q(ts.params, PLUS_ROW))
    if ts.replay is not None:  # a buffer that has seen a priority above the initial 1
        ts = ts._replace(replay=ts.replay._replace(max_priority=jnp.float32(7.0)))
    learner, bank, world = config.learner, seed.bank, seed.world
    acted = jax.jit(lambda t: act(t, learner, bank, seed.net, world))(ts)
    stored = jax.jit(lambda t, a, on: store(t, a, on, learner, bank, world))(ts, acted, active)
    return acted, stored, config


def test_prioritized_replay_gives_a_new_transition_the_largest_priority() -> None:
    _, stored, _ = _stored("proposed", active=True)
    replay = stored.replay
    assert int(replay.size) == 1 and int(replay.pointer) == 1
    assert float(replay.priority[0]) == 7.0
    assert float(replay.priority[1:].sum()) == 0.0
    np.testing.assert_allclose(float(replay.block_sum.sum()), 7.0)  # the sampler sees it
    first = replay.data
    assert int(first.action[0]) == 0 and float(first.reward[0]) == -1.0
    np.testing.assert_array_equal(first.position[0], [0, 0, 0])
    np.testing.assert_array_equal(first.next_position[0], [1, 0, 0])


def test_a_seed_that_no_longer_runs_stores_nothing() -> None:
    _, stored, _ = _stored("proposed", active=False)
    assert int(stored.replay.size) == 0 and float(stored.replay.priority.sum()) == 0.0


def test_shaping_adds_the_potentials_difference() -> None:
    acted, stored, config = _stored("dqn-rs", active=True)
    goal, k, gamma = jnp.asarray([3, 3, 2]), config.learner.shaping_scale, config.learner.gamma
    phi = shaping_potential(jnp.asarray([0, 0, 0]), goal, k)
    phi_next = shaping_potential(jnp.asarray([1, 0, 0]), goal, k)
    np.testing.assert_allclose(float(stored.item.reward), -1.0 + gamma * phi_next - phi, rtol=1e-6)
    assert float(acted.res.reward) == -1.0  # the MDP's own reward is left for the metrics
