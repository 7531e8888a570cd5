"""Greedy evaluation of trained networks: the rollout from the start and the policy field.

The greedy action uses the tie-break exactly where the learner used it in training, so the path
a learner is judged on is the path its own rule produces.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.learn.config import TrainConfig
from uavnav.learn.dqn import MapBank, greedy_action
from uavnav.learn.networks import QParams, apply_mlp
from uavnav.maps.grid import GridMap
from uavnav.mdp import core
from uavnav.mdp.observations import observe

OUTCOMES = {core.OUTCOME_GOAL: "goal", core.OUTCOME_OBSTACLE: "obstacle"}


@dataclass(frozen=True)
class GreedyRollout:
    """One seed's greedy episode from the start."""

    success: bool
    steps: int
    outcome: str
    """"goal", "obstacle" or "timeout"."""
    path: np.ndarray
    """(K, 3) visited cells, start included."""


def _single_bank(grid: GridMap) -> MapBank:
    return MapBank(
        occupancy=jnp.asarray(grid.occupancy)[None],
        start=jnp.asarray(grid.start, dtype=jnp.int32)[None],
        goal=jnp.asarray(grid.goal, dtype=jnp.int32)[None],
    )


def policy_field(params: QParams, grid: GridMap, config: TrainConfig) -> np.ndarray:
    """int (R, C, A): the greedy action of every free cell, −1 on obstacles."""
    bank = _single_bank(grid)
    envp = core.env_params(grid)
    cells = jnp.asarray(np.argwhere(np.ones(grid.shape, dtype=bool)), dtype=jnp.int32)
    zero = jnp.int32(0)

    def act(cell: jax.Array) -> jax.Array:
        q = apply_mlp(params, observe(envp, cell, config.observation))
        return greedy_action(q, bank, zero, cell, config.learner)

    actions = np.asarray(jax.jit(jax.vmap(act))(cells)).reshape(grid.shape)
    return np.where(grid.occupancy, -1, actions).astype(np.int64)


def greedy_rollout(params: QParams, grid: GridMap, config: TrainConfig) -> GreedyRollout:
    """Follow the greedy policy from the start until goal, obstacle or ``max_steps``."""
    field = policy_field(params, grid, config)
    envp = core.env_params(grid)
    step = jax.jit(lambda s, a: core.step(envp, s, a, config.mdp))
    state = core.reset(envp)
    path = [tuple(int(v) for v in grid.start)]
    outcome = "timeout"
    for _ in range(config.mdp.max_steps):
        action = int(field[path[-1]])
        res = step(state, jnp.int32(action))
        state = res.state
        path.append(tuple(int(v) for v in np.asarray(state.position)))
        if bool(res.terminated):
            outcome = OUTCOMES.get(int(res.outcome), "obstacle")
            break
    return GreedyRollout(
        success=outcome == "goal",
        steps=len(path) - 1,
        outcome=outcome,
        path=np.asarray(path, dtype=np.int64),
    )
