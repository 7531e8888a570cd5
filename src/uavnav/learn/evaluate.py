"""Greedy evaluation of trained networks: the rollout from the start and the policy field.

The greedy action uses the tie-break exactly where the learner used it in training, so the path
a learner is judged on is the path its own rule produces.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.learn.bank import MapBank, env_params, map_bank
from uavnav.learn.config import TrainConfig
from uavnav.learn.dqn import greedy_action
from uavnav.learn.networks import QParams, q_values
from uavnav.learn.planner import plan_spec, q_map
from uavnav.learn.rollout import greedy_rollouts
from uavnav.maps.grid import GridMap
from uavnav.mdp.core import OUTCOME_NAMES
from uavnav.mdp.observations import observe


@dataclass(frozen=True)
class GreedyRollout:
    """One seed's greedy episode from the start."""

    success: bool
    steps: int
    outcome: str
    """"goal", "obstacle" or "timeout"."""
    path: np.ndarray
    """(K, 3) visited cells, start included."""


#: Cells whose greedy action one compiled call computes: the evaluation holds this many cells'
#: observations and activations at a time, whatever the map's size (a 3.5 M-cell map at once
#: was measured to take 2.0 GiB for coords and (64, 64)).
FIELD_CHUNK = 2**18


@partial(jax.jit, static_argnames="config")
def _plan(params: QParams, bank: MapBank, config: TrainConfig) -> jax.Array:
    """The planner's Q (R, C, A, 6) of every cell of the bank's only map: one plan per field."""
    envp = env_params(bank, 0)
    return q_map(params, envp.occupancy, envp.goal, plan_spec(config.learner, config.mdp))


@partial(jax.jit, static_argnames="config")
def _greedy_actions(
    params: QParams, bank: MapBank, cells: jax.Array, planned: jax.Array | None, config: TrainConfig
) -> jax.Array:
    """Greedy action of each cell (N, 3) of the bank's only map (``planned``: the planner's Q
    of every cell, else None): compiled once per config and shape, not once per seed."""
    envp = env_params(bank, 0)
    zero = jnp.int32(0)

    def act(cell: jax.Array) -> jax.Array:
        if planned is not None:
            q = planned[cell[0], cell[1], cell[2]]
        else:
            q = q_values(
                params, observe(envp, cell, config.observation), config.learner.input_octaves
            )
        return greedy_action(q, bank, zero, cell, config.learner)

    return jax.vmap(act)(cells)


def policy_field(params: QParams, grid: GridMap, config: TrainConfig) -> np.ndarray:
    """int (R, C, A): the greedy action of every free cell, −1 on obstacles; computed
    :data:`FIELD_CHUNK` cells at a time (the last chunk padded, so one compilation serves)."""
    bank = map_bank(grid)
    planned = _plan(params, bank, config) if config.learner.network == "planner" else None
    n = grid.n_cells
    chunk = min(FIELD_CHUNK, n)
    actions = np.empty(n, np.int64)
    for lo in range(0, n, chunk):
        index = np.minimum(np.arange(lo, lo + chunk), n - 1)
        cells = np.stack(np.unravel_index(index, grid.shape), axis=-1).astype(np.int32)
        got = np.asarray(_greedy_actions(params, bank, jnp.asarray(cells), planned, config))
        actions[lo : lo + chunk] = got[: n - lo]
    return np.where(grid.occupancy, -1, actions.reshape(grid.shape)).astype(np.int64)


def greedy_rollout(params: QParams, grid: GridMap, config: TrainConfig) -> GreedyRollout:
    """Follow the greedy policy from the start until goal, obstacle or ``max_steps``: one seed's
    :func:`~uavnav.learn.rollout.greedy_rollouts` on the run's map."""
    one_seed = jax.tree.map(lambda x: x[None], params)
    batch = greedy_rollouts(one_seed, map_bank(grid), config)
    steps = int(batch.steps[0, 0])
    outcome = OUTCOME_NAMES[int(batch.outcome[0, 0])]
    return GreedyRollout(
        success=outcome == "goal",
        steps=steps,
        outcome=outcome,
        path=np.asarray(batch.paths[0, 0, : steps + 1], dtype=np.int64),
    )
