"""How a belief grew during an episode, kept as a list of changes, and the file that holds it.

Each step's belief is reduced to one state a cell (:data:`UNKNOWN`, :data:`FREE`,
:data:`OCCUPIED`, as :func:`uavnav.mdp.belief.occupied` and ``known`` define them); only the
cells whose state changed are kept, so an episode costs 9 bytes a change instead of a grid a
step. Step 0 is the belief after the first scan (before any move), step ``t`` the belief after
move ``t``'s scan: the drone stands at ``path[t]`` of ``navigate.json``.

``belief_seed{K}.npz`` holds the final belief (``log_odds``, ``known``, ``shape``) and, since the
growth was recorded, ``change_step`` (int32), ``change_cell`` (int32, the cell's index in the
C-order flattened grid), ``change_state`` (int8) sorted by step, and ``last_step`` (int32, the
last step recorded; changes may end before it). :func:`read_belief` reads both kinds of file.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from uavnav.errors import RunFolderError
from uavnav.io import atomic_path
from uavnav.mdp.belief import Belief, BeliefConfig, occupied

UNKNOWN, FREE, OCCUPIED = 0, 1, 2
"""A cell's believed state: never seen, seen and believed free, believed occupied."""

STATE_NAMES = ("unknown", "free", "occupied")


def cell_states(known: np.ndarray, blocked: np.ndarray) -> np.ndarray:
    """int8 (R·C·A,): each cell's believed state, from ``known`` and the believed-occupied mask."""
    known = np.asarray(known, bool).reshape(-1)
    blocked = np.asarray(blocked, bool).reshape(-1)
    return known.view(np.int8) + (known & blocked).view(np.int8)  # 0, FREE 1, OCCUPIED 2


@dataclass(frozen=True)
class BeliefGrowth:
    """Every change of a cell's believed state in an episode, sorted by step."""

    step: np.ndarray
    """int32 (N,): the step after which the cell had its new state."""
    cell: np.ndarray
    """int32 (N,): the cell's index in the C-order flattened grid."""
    state: np.ndarray
    """int8 (N,): the state it took (:data:`UNKNOWN`, :data:`FREE`, :data:`OCCUPIED`)."""
    last_step: int
    """The last step recorded (the episode's moves)."""

    def replay(self, n_cells: int) -> Iterator[np.ndarray]:
        """Every step's states, 0 … :attr:`last_step` (one int8 array, updated in place: copy
        what is kept)."""
        states = np.zeros(n_cells, np.int8)
        bounds = np.searchsorted(self.step, np.arange(self.last_step + 2))
        for t in range(self.last_step + 1):
            lo, hi = bounds[t], bounds[t + 1]
            states[self.cell[lo:hi]] = self.state[lo:hi]
            yield states

    def states_at(self, step: int, n_cells: int) -> np.ndarray:
        """int8 (R·C·A,): the believed states after ``step``."""
        upto = np.searchsorted(self.step, step, side="right")
        states = np.zeros(n_cells, np.int8)
        states[self.cell[:upto]] = self.state[:upto]  # later changes of a cell overwrite
        return states


class GrowthRecorder:
    """Takes each step's belief (as the navigate loop already has it) and keeps what changed."""

    def __init__(self, n_cells: int) -> None:
        self._states = np.zeros(n_cells, np.int8)
        self._steps: list[np.ndarray] = []
        self._cells: list[np.ndarray] = []
        self._new: list[np.ndarray] = []
        self._last = -1

    def see(self, step: int, known: np.ndarray, blocked: np.ndarray) -> None:
        """The belief after ``step`` (steps in increasing order; a step seen again adds the
        changes since)."""
        states = cell_states(known, blocked)
        changed = np.flatnonzero(states != self._states).astype(np.int32)
        self._steps.append(np.full(changed.size, step, np.int32))
        self._cells.append(changed)
        self._new.append(states[changed])
        self._states = states
        self._last = max(self._last, step)

    def growth(self) -> BeliefGrowth:
        """What was seen so far."""
        if not self._steps:
            empty = np.zeros(0, np.int32)
            return BeliefGrowth(empty, empty, np.zeros(0, np.int8), 0)
        return BeliefGrowth(
            np.concatenate(self._steps),
            np.concatenate(self._cells),
            np.concatenate(self._new).astype(np.int8),
            self._last,
        )


@dataclass(frozen=True)
class BeliefRecord:
    """What ``belief_seed{K}.npz`` holds."""

    log_odds: np.ndarray
    """float32 (R, C, A): the final belief's log-odds (0 where unknown)."""
    known: np.ndarray
    """bool (R, C, A): the cells any scan updated."""
    growth: BeliefGrowth | None
    """The steps' changes; None in a file written before they were recorded."""

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(n) for n in self.known.shape)  # type: ignore[return-value]

    def final_states(self, cfg: BeliefConfig) -> np.ndarray:
        """int8 (R·C·A,): the final belief's states, by :func:`uavnav.mdp.belief.occupied`."""
        belief = Belief(jnp.asarray(self.log_odds), jnp.asarray(self.known))
        return cell_states(self.known, np.asarray(occupied(belief, cfg)))


def belief_file(folder: str | os.PathLike[str], seed: int, row: str | None = None) -> Path:
    """Where a run folder keeps a seed's belief: ``belief_seed{K}.npz`` in a navigate folder,
    ``{row}_belief_seed{K}.npz`` beside a compare run's ``navigate/{row}.json``."""
    name = f"belief_seed{seed}.npz"
    return Path(folder) / (name if row is None else f"{row}_{name}")


def write_belief(
    path: str | os.PathLike[str],
    log_odds: np.ndarray,
    known: np.ndarray,
    growth: BeliefGrowth | None,
) -> Path:
    """Write ``belief_seed{K}.npz`` atomically (compressed)."""
    arrays = {
        "log_odds": np.asarray(log_odds, np.float32),
        "known": np.asarray(known, bool),
        "shape": np.asarray(np.shape(known)),
    }
    if growth is not None:
        arrays |= {
            "change_step": growth.step.astype(np.int32),
            "change_cell": growth.cell.astype(np.int32),
            "change_state": growth.state.astype(np.int8),
            "last_step": np.int32(growth.last_step),
        }
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, **arrays)
    return Path(path)


def read_belief(path: str | os.PathLike[str]) -> BeliefRecord:
    """``belief_seed{K}.npz``, with or without the growth (a damaged file is refused, named)."""
    try:
        with np.load(path) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError, EOFError) as exc:
        raise RunFolderError(f"{path}: not a readable belief file ({exc})") from exc
    lacking = [k for k in ("log_odds", "known", "shape") if k not in arrays]
    if lacking:
        raise RunFolderError(f"{path} lacks {lacking}")
    shape = tuple(int(n) for n in arrays["shape"])
    if arrays["known"].shape != shape or arrays["log_odds"].shape != shape:
        raise RunFolderError(f"{path}: log_odds and known must have its shape {list(shape)}")
    growth = None
    keys = ("change_step", "change_cell", "change_state", "last_step")
    present = [k for k in keys if k in arrays]
    if present and len(present) < len(keys):
        raise RunFolderError(f"{path} holds {present} but not all of {list(keys)}")
    if present:
        growth = BeliefGrowth(
            arrays["change_step"].astype(np.int32),
            arrays["change_cell"].astype(np.int32),
            arrays["change_state"].astype(np.int8),
            int(arrays["last_step"]),
        )
        if np.any(np.diff(growth.step) < 0) or np.any(growth.cell >= np.prod(shape)):
            raise RunFolderError(f"{path}: its changes are not sorted by step or leave the grid")
    return BeliefRecord(arrays["log_odds"], arrays["known"].astype(bool), growth)
