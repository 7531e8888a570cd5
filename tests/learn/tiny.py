"""Tiny maps and budgets that keep the training tests to seconds."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from uavnav.learn.bank import MapBank, map_bank
from uavnav.learn.config import TrainConfig
from uavnav.learn.dqn import make_optimizer
from uavnav.learn.initial_state import initial_state
from uavnav.learn.memory import network_input_size
from uavnav.learn.networks import QParams
from uavnav.learn.q_function import QFunction, q_function
from uavnav.learn.sensing import LearnerWorld, learner_world
from uavnav.learn.state import TrainState
from uavnav.maps.grid import GridMap

MAX_STEPS = 30

#: Small buffer, early learning, fast ε decay, short episodes.
TINY_OVERRIDES = (
    "learner.buffer_size=256",
    "learner.batch_size=32",
    "learner.learning_starts=64",
    "learner.target_update=50",
    "learner.epsilon_decay=0.02",
    f"mdp.max_steps={MAX_STEPS}",
)


def empty_grid() -> GridMap:
    """4×4×3, no obstacles, start and goal at opposite corners (A*: 3 + 3 + 2 = 8 steps)."""
    return GridMap(np.zeros((4, 4, 3), dtype=bool), start=(0, 0, 0), goal=(3, 3, 2), name="tiny")


def pillar_grid() -> GridMap:
    """4×4×3 with a full-height pillar at (1, 1) and a block at (2, 2, 1): obstacles to hit."""
    occ = np.zeros((4, 4, 3), dtype=bool)
    occ[1, 1, :] = True
    occ[2, 2, 1] = True
    return GridMap(occ, start=(0, 0, 0), goal=(3, 3, 2), name="pillar")


def assert_unshaped_returns(
    reward: np.ndarray, steps: np.ndarray, success: np.ndarray, max_steps: int
) -> None:
    """Each episode's return is the MDP's, given its length and outcome (obstacles terminate).

    Every step but the last pays −1; the last pays +100 at the goal, −100 on an obstacle and
    −1 when truncated. An episode without success that ended before ``max_steps`` hit an
    obstacle; one that lasted ``max_steps`` either hit one on its last step or was truncated.
    """
    reward, steps = np.asarray(reward, float), np.asarray(steps, float)
    success = np.asarray(success, bool)
    before_last = -(steps - 1.0)
    obstacle = before_last - 100.0
    expected = np.where(success, before_last + 100.0, obstacle)
    truncated = before_last - 1.0
    ok = (reward == expected) | (~success & (steps == max_steps) & (reward == truncated))
    assert np.all(ok), f"episodes {np.flatnonzero(~ok) + 1}: returns {reward[~ok]}"


class OneSeed(NamedTuple):
    """One seed's state before its first step, and the static parts the loop's steps take."""

    state: TrainState
    bank: MapBank
    net: QFunction
    world: LearnerWorld
    optimizer: optax.GradientTransformation


def one_seed(config: TrainConfig, grid: GridMap, seed: int = 0) -> OneSeed:
    """What :func:`uavnav.learn.train.make_train` builds for ``config`` on ``grid``, unbatched."""
    bank = map_bank(grid)
    net = q_function(config, bank)
    world = learner_world(config, bank, net)
    optimizer = make_optimizer(config.learner)
    obs_size = network_input_size(config, grid.shape)
    init = jax.jit(lambda k: initial_state(k, config, bank, obs_size, optimizer, net.plan_values))
    state = init(jax.random.PRNGKey(seed))  # compiled: one program, not hundreds of small ones
    return OneSeed(state, bank, net, world, optimizer)


def constant_q(params: QParams, q: list[float]) -> QParams:
    """An MLP of ``params``' shapes whose Q-values are ``q`` (6,) in every state: zero weights,
    the last layer's bias ``q``."""
    zeros = jax.tree.map(jnp.zeros_like, params)
    return (*zeros[:-1], zeros[-1]._replace(b=jnp.asarray(q, jnp.float32)))
