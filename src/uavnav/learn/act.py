"""Acting, the first step of a training-loop iteration: one seed's ε-greedy move.

A step draws all its uniforms at once, so a seed's draws depend only on its own key; they are
read by the names below. The greedy move is the argmax of Q, or the paper's tie-break
(:mod:`uavnav.learn.tiebreak`) on the world's geometry: validity of each move and its next
cell's distance to the goal.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavnav.learn.bank import MapBank, env_params
from uavnav.learn.config import LearnerConfig
from uavnav.learn.dqn import epsilon_at, greedy_from_geometry
from uavnav.learn.q_function import QFunction
from uavnav.learn.sensing import LearnerWorld
from uavnav.learn.state import Acted, TrainState

#: Positions of a step's uniforms: whether to explore, which random action, the next episode's
#: map, then (exploring starts only) whether to start anywhere and on which free cell.
EXPLORE, RANDOM_ACTION, NEXT_MAP, START_ANYWHERE, START_CELL = range(5)


def step_draw_count(learner: LearnerConfig) -> int:
    """Uniforms a step draws before its replay draws (the last two for exploring starts only)."""
    return 5 if learner.exploring_starts else 3


def replay_draws(u: jax.Array, learner: LearnerConfig) -> jax.Array:
    """The step's uniforms that pick the replayed batch."""
    return u[step_draw_count(learner) :]


def epsilon_greedy(
    u: jax.Array,
    eps: jax.Array,
    q: jax.Array,
    geometry: tuple[jax.Array, jax.Array],
    learner: LearnerConfig,
) -> jax.Array:
    """A uniformly random action with probability ε, else the greedy one for ``q`` (6,) on the
    move ``geometry`` (validity (6,), goal distance (6,))."""
    explore = u[EXPLORE] < eps
    return jnp.where(
        explore,
        jnp.minimum((u[RANDOM_ACTION] * 6).astype(jnp.int32), 5),
        greedy_from_geometry(q, *geometry, learner),
    ).astype(jnp.int32)


def act(
    ts: TrainState, learner: LearnerConfig, bank: MapBank, net: QFunction, world: LearnerWorld
) -> Acted:
    """One seed's step: draw, observe, pick an action ε-greedily and take it in the world."""
    key, k_step = jax.random.split(ts.key)
    u = jax.random.uniform(k_step, (step_draw_count(learner) + learner.effective_batch,))
    m = ts.map_index
    position = world.cell(ts.env)
    obs = world.observe(m, ts.env, ts.target_params)
    q = net.of_state(ts.params, ts.value_maps, m, position, obs)
    clock = ts.episode if learner.epsilon_unit == "episode" else ts.total_steps
    eps = epsilon_at(clock, learner)
    action = epsilon_greedy(u, eps, q, world.geometry(m, ts.env), learner)
    res = world.step(env_params(bank, m), ts.env, action)
    return Acted(key, u, q, eps, obs, position, action, res)
