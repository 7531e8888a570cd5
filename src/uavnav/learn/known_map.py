"""A network trained without a sensor, deciding on the true map: the ``uavnav navigate --policy
RUN --set sensor.kind=none`` navigator of a ``train`` or ``train-generalist`` run.

Its decision at a cell is the greedy action the run's own evaluation takes there
(:func:`uavnav.learn.rollout.greedy_rollouts`, eval.json's path): the MLP on the observation of
that cell (coords, one-hot or the patch, through Fourier features when they are on), or the
planner's Q-values read from one plan of the whole map; the tie-break where the learner used
one. The planner plans when it first meets a map (its first decision, whose time therefore
holds the plan) and again only when it is handed another map: on the known map the map never
changes, so a plan per decision would repeat the same sweeps.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.learn.bank import MapBank
from uavnav.learn.config import TrainConfig
from uavnav.learn.dqn import greedy_action
from uavnav.learn.networks import q_values
from uavnav.learn.planner import plan_spec, q_map
from uavnav.learn.sensing import LearnedDecision
from uavnav.mdp.core import EnvParams
from uavnav.mdp.observations import observe, pad_occupancy, patch_features


class KnownMapNavigator:
    """One seed's network of a run trained without a sensor, reading the true map (the view's
    ``blocked``, which on the known map is the map itself)."""

    def __init__(self, params: Any, config: TrainConfig, label: str) -> None:
        self.name = label
        lcfg, ocfg = config.learner, config.observation
        self.planner = lcfg.network == "planner"
        zero = jnp.int32(0)

        def act(occupancy: jax.Array, goal: jax.Array, cell: jax.Array, ahead: Any) -> jax.Array:
            bank = MapBank(occupancy[None], goal[None], goal[None])
            if self.planner:
                q = ahead[cell[0], cell[1], cell[2]]
            elif ocfg.kind == "patch":
                obs = patch_features(ahead, zero, cell, goal, occupancy.shape, ocfg.patch_radius)
                q = q_values(params, obs, lcfg.input_octaves)
            else:
                envp = EnvParams(occupancy, goal, goal)
                q = q_values(params, observe(envp, cell, ocfg), lcfg.input_octaves)
            return greedy_action(q, bank, zero, cell, lcfg)

        def prepare(occupancy: jax.Array, goal: jax.Array) -> Any:
            """What is computed once per map: the planner's Q of every cell, the padded map of
            a patch observation (nothing otherwise)."""
            if self.planner:
                return q_map(params, occupancy, goal, plan_spec(lcfg, config.mdp))
            if ocfg.kind == "patch":
                return pad_occupancy(occupancy[None], ocfg.patch_radius)
            return jnp.zeros(())

        self._act = jax.jit(act)
        self._prepare = jax.jit(prepare)
        self._map: np.ndarray | None = None
        self._ahead: Any = None

    def reset(self, shape: tuple[int, int, int], goal: tuple[int, int, int]) -> None:
        self._goal = jnp.asarray(goal, jnp.int32)
        self._map = None
        # compile now, so that the first decision's time is the decision's (and, for the
        # planner, the plan's), not XLA's
        empty = jnp.zeros(shape, bool)
        ahead = self._prepare(empty, self._goal)
        self._act(empty, self._goal, jnp.zeros(3, jnp.int32), ahead).block_until_ready()

    def decide(self, view: Any) -> LearnedDecision:
        """The network's greedy move at the view's cell (shaped as
        :class:`~uavnav.plan.navigators.Decision`); a new map is prepared first."""
        blocked = view.blocked
        if self._map is None or (
            blocked is not self._map and not np.array_equal(blocked, self._map)
        ):
            self._map = blocked
            self._occupancy = jnp.asarray(blocked)
            self._ahead = self._prepare(self._occupancy, self._goal)
        cell = jnp.asarray(view.cell, jnp.int32)
        action = int(self._act(self._occupancy, self._goal, cell, self._ahead))
        return LearnedDecision(action, False, 0)
