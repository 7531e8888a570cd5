"""Storing, the second step of a training-loop iteration: the step's transition, with the reward
the learner learns from, written to the replay buffer.

The learning reward is the MDP's plus the switches' terms: potential-based shaping
γ·Φ(s′) − Φ(s) (Φ = 0 past a terminal step) and a count bonus β/√N(s′) over the run's visits.
With prioritized replay a new transition enters at the buffer's largest priority so far
(:func:`uavnav.learn.replay.insert`), so it is replayed at least once soon.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavnav.learn import replay as rb
from uavnav.learn.bank import MapBank
from uavnav.learn.config import LearnerConfig
from uavnav.learn.dqn import shaping_potential
from uavnav.learn.sensing import LearnerWorld
from uavnav.learn.state import Acted, Stored, TrainState
from uavnav.mdp import core


def learning_reward(
    ts: TrainState,
    acted: Acted,
    next_position: jax.Array,
    active: jax.Array,
    learner: LearnerConfig,
    bank: MapBank,
) -> tuple[jax.Array, jax.Array | None]:
    """The step's reward with shaping and the count bonus when on, and the visit counts with
    the next cell counted (``active`` seeds only; None without the count bonus)."""
    res, position, m = acted.res, acted.position, ts.map_index
    reward = res.reward
    if learner.reward_shaping:
        goal = bank.goal[m]
        phi = shaping_potential(position, goal, learner.shaping_scale)
        phi_next = jnp.where(
            res.terminated, 0.0, shaping_potential(next_position, goal, learner.shaping_scale)
        )
        reward = reward + learner.gamma * phi_next - phi
    visits = ts.visits
    if learner.count_bonus:
        cell = (m, next_position[0], next_position[1], next_position[2])
        visits = visits.at[cell].add(active.astype(jnp.int32))
        count = jnp.maximum(visits[cell], 1).astype(jnp.float32)
        reward = reward + learner.count_bonus_scale / jnp.sqrt(count)
    return reward, visits


def store(
    ts: TrainState,
    acted: Acted,
    active: jax.Array,
    learner: LearnerConfig,
    bank: MapBank,
    world: LearnerWorld,
) -> Stored:
    """One seed's transition, inserted into its buffer where ``active`` (kept, not inserted,
    without replay: it is then the batch of one)."""
    m, res = ts.map_index, acted.res
    next_position = world.cell(res.state)
    reward, visits = learning_reward(ts, acted, next_position, active, learner, bank)
    next_valid, next_distance = world.geometry(m, res.state)
    item = rb.Transition(
        obs=acted.obs,
        position=acted.position,
        action=acted.action,
        reward=reward,
        next_obs=world.observe(m, res.state, ts.target_params),
        next_position=next_position,
        done=res.terminated,
        goal=res.outcome == core.OUTCOME_GOAL,
        map_index=m,
        next_valid=next_valid,
        next_distance=next_distance,
    )
    replay = ts.replay if learner.replay == "none" else rb.insert(ts.replay, item, active)
    return Stored(item, replay, visits)
