"""The bank of maps a run trains on: one map or many of one shape, stacked on a leading axis.

Training, greedy evaluation and the rule's roll-outs all index a map of the bank by a traced
integer, so they compile once whatever the map; this module builds the bank from grids and
gives what a map of it means to the MDP (its :class:`~uavnav.mdp.core.EnvParams`) and where
exploring starts may begin on it.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.errors import MapError
from uavnav.maps.grid import GridMap
from uavnav.mdp import core


class MapBank(NamedTuple):
    """The maps an agent trains on (one for the paper's setting), stacked on a leading axis."""

    occupancy: jax.Array
    """bool (M, R, C, A)."""
    start: jax.Array
    """int32 (M, 3)."""
    goal: jax.Array
    """int32 (M, 3)."""


def map_bank(grids: list[GridMap] | GridMap) -> MapBank:
    """Stack maps of one shape into a bank (a single map is a bank of one)."""
    grids = [grids] if isinstance(grids, GridMap) else list(grids)
    shapes = {g.shape for g in grids}
    if len(shapes) != 1:
        raise MapError(f"maps trained together must share one shape, got {sorted(shapes)}")
    return MapBank(
        occupancy=jnp.asarray(np.stack([g.occupancy for g in grids])),
        start=jnp.asarray(np.array([g.start for g in grids], dtype=np.int32)),
        goal=jnp.asarray(np.array([g.goal for g in grids], dtype=np.int32)),
    )


def env_params(bank: MapBank, m: jax.Array | int) -> core.EnvParams:
    """The MDP's parameters of map ``m`` of the bank."""
    return core.EnvParams(bank.occupancy[m], bank.start[m], bank.goal[m])


def free_starts(bank: MapBank) -> tuple[jax.Array, jax.Array]:
    """Where exploring starts may begin on each map: free cells other than the goal, (M, K, 3)
    padded with each map's first such cell, and how many there are, (M,)."""
    occupancy, goal = np.asarray(bank.occupancy), np.asarray(bank.goal)
    per_map = []
    for occ, g in zip(occupancy, goal, strict=True):
        free = ~occ
        free[tuple(g)] = False
        per_map.append(np.argwhere(free).astype(np.int32))
    width = max(len(c) for c in per_map)
    cells = np.stack([np.concatenate([c, np.repeat(c[:1], width - len(c), 0)]) for c in per_map])
    return jnp.asarray(cells), jnp.asarray([len(c) for c in per_map], dtype=jnp.int32)
