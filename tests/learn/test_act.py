"""The acting step: ε-greedy around the tie-break, and the move taken in the world."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.learn.act import act
from uavnav.learn.config import train_config
from uavnav.mdp import core

from .tiny import TINY_OVERRIDES, constant_q, one_seed, pillar_grid

GREEDY = ["learner.epsilon_start=0.0", "learner.epsilon_end=0.0"]


def _acted_from(variant: str, q: list[float]) -> tuple[object, object]:
    """One step from (1, 0, 0), beside the pillar at (1, 1, ·), with Q-values ``q`` everywhere."""
    config = train_config(variant, overrides=[*TINY_OVERRIDES, *GREEDY])
    seed = one_seed(config, pillar_grid())
    ts = seed.state
    ts = ts._replace(
        params=constant_q(ts.params, q),
        env=ts.env._replace(position=jnp.asarray([1, 0, 0], jnp.int32)),
    )
    acted = jax.jit(lambda t: act(t, config.learner, seed.bank, seed.net, seed.world))(ts)
    return acted, config


def test_with_no_exploration_the_tiebreak_steps_around_an_obstacle() -> None:
    # +col (action 2) has the best Q but leads into the pillar; +row (action 0) is within the
    # tie-break's δ = 1 and free, so the proposed learner takes it.
    q = [0.5, -10.0, 1.0, -10.0, -10.0, -10.0]
    acted, config = _acted_from("proposed", q)
    assert config.learner.tiebreak and config.learner.tiebreak_delta == 1.0
    assert float(acted.eps) == 0.0
    assert int(acted.action) == 0
    np.testing.assert_array_equal(acted.res.state.position, [2, 0, 0])
    assert int(acted.res.outcome) == core.OUTCOME_NONE
    np.testing.assert_allclose(acted.q, q)
    np.testing.assert_array_equal(acted.position, [1, 0, 0])


def test_without_the_tiebreak_the_argmax_flies_into_it() -> None:
    acted, _ = _acted_from("dqn-er", [0.5, -10.0, 1.0, -10.0, -10.0, -10.0])
    assert int(acted.action) == 2
    assert int(acted.res.outcome) == core.OUTCOME_OBSTACLE and bool(acted.res.terminated)
