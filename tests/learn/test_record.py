"""The recording step: an episode's reward and steps counted, written where it ends, and the
next episode begun at the start."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.learn.act import act
from uavnav.learn.config import train_config
from uavnav.learn.episode_metrics import EpisodeTotals
from uavnav.learn.record import record
from uavnav.learn.store import store
from uavnav.learn.update import skip_learning

from .tiny import TINY_OVERRIDES, constant_q, empty_grid, one_seed

PLUS_ALT = [-10.0, -10.0, -10.0, -10.0, 1.0, -10.0]  # +alt: from (3, 3, 1) onto the goal (3, 3, 2)
GREEDY = ["learner.epsilon_start=0.0", "learner.epsilon_end=0.0"]


def _recorded(position: list[int], active: bool = True):
    """A seed three steps (−3) into its first episode takes the +alt step from ``position``."""
    config = train_config("proposed", overrides=[*TINY_OVERRIDES, *GREEDY])
    seed = one_seed(config, empty_grid())
    z = jnp.float32(0.0)
    ts = seed.state._replace(
        params=constant_q(seed.state.params, PLUS_ALT),
        env=seed.state.env._replace(position=jnp.asarray(position, jnp.int32), time=jnp.int32(3)),
        totals=EpisodeTotals(jnp.float32(-3.0), jnp.int32(3), z, jnp.int32(0), jnp.float32(3.0)),
        total_steps=jnp.int32(3),
    )
    learner, bank, world = config.learner, seed.bank, seed.world
    statics = dict(config=config, bank=bank, world=world, starts=None)

    @jax.jit
    def step(ts, on):
        acted = act(ts, learner, bank, seed.net, world)
        stored = store(ts, acted, on, learner, bank, world)
        learned = skip_learning(ts, stored, jnp.bool_(False))
        return record(ts, acted, stored, learned, on, **statics)

    return ts, step(ts, jnp.bool_(active))


def test_the_step_that_reaches_the_goal_writes_the_episode() -> None:
    _, after = _recorded([3, 3, 1])
    m = after.metrics
    assert float(m.reward[0]) == -3.0 + 100.0  # three −1 steps, then the goal's +100
    assert float(m.steps[0]) == 4.0
    assert float(m.success[0]) == 1.0
    assert float(m.mean_q[0]) == (3.0 + 1.0) / 4.0  # the Q sum so far, then max Q = 1
    assert np.isnan(m.loss[0])  # no update in the episode
    assert np.all(np.isnan(m.reward[1:]))
    assert int(after.episode) == 1 and int(after.total_steps) == 4
    np.testing.assert_array_equal(after.env.position, [0, 0, 0])  # the next episode's start
    assert int(after.env.time) == 0
    assert float(after.totals.reward) == 0.0 and int(after.totals.steps) == 0


def test_a_step_within_the_episode_adds_to_its_totals() -> None:
    _, after = _recorded([0, 0, 0])
    assert float(after.totals.reward) == -4.0 and int(after.totals.steps) == 4
    assert int(after.episode) == 0 and np.all(np.isnan(after.metrics.reward))
    np.testing.assert_array_equal(after.env.position, [0, 0, 1])


def test_a_seed_that_no_longer_runs_keeps_its_state() -> None:
    ts, after = _recorded([3, 3, 1], active=False)
    assert int(after.episode) == 0 and int(after.total_steps) == 3
    assert np.all(np.isnan(after.metrics.reward))
    np.testing.assert_array_equal(after.env.position, [3, 3, 1])
    np.testing.assert_array_equal(after.key, ts.key)
    assert float(after.totals.reward) == -3.0
