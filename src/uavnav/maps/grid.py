"""The map records: a boolean 3D occupancy grid with its metric frame, start and goal
(:class:`GridMap`), and the bare grid with its frame that a metric source reads before start and
goal are placed (:class:`MetricGrid`).

Axes are (row, col, altitude). A cell index ``(r, c, a)`` has its centre at metric coordinates
``origin + (index + 0.5) * cell_size`` with x along rows, y along columns and z along altitude
(metres). ``True`` in ``occupancy`` means an obstacle.

A grid is saved and loaded in the public ``.npz`` format of :mod:`uavnav.maps.npz_format`; the
checks of its values (cells, cell size, origin, the size cap) are :mod:`uavnav.maps.checks`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy import ndimage

from uavnav.errors import MapError, UnreachableGoalError
from uavnav.maps.checks import as_cell, as_cell_size, as_origin, check_size
from uavnav.maps.npz_format import read_npz, write_npz

Cell = tuple[int, int, int]

#: The six unit moves, in action order: +row, -row, +col, -col, +altitude, -altitude.
MOVES = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.int32
)
ACTION_NAMES = ("+row", "-row", "+col", "-col", "+alt", "-alt")


@dataclass(frozen=True, eq=False)
class GridMap:
    """A validated 3D occupancy grid with start and goal cells.

    Construction checks everything (shape, dtype, start/goal inside and free, cell size); a goal
    that cannot be reached is only checked by :meth:`require_reachable`, since some tools (the
    map viewer) should still open such a map.
    """

    occupancy: np.ndarray
    """bool (R, C, A); True = obstacle."""
    start: Cell
    """Start cell (row, col, altitude)."""
    goal: Cell
    """Goal cell (row, col, altitude)."""
    cell_size: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Edge length of a cell along rows, cols, altitude (metres)."""
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Metric position of the grid's corner (metres)."""
    name: str = field(default="map")
    """Label used in figures and reports."""

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupancy)
        if occ.ndim != 3:
            raise MapError(
                f"occupancy must be a 3D array (rows, cols, altitudes), got {occ.ndim}D "
                f"shape {occ.shape}"
            )
        if occ.dtype != np.bool_:
            raise MapError(f"occupancy must be boolean (True = obstacle), got dtype {occ.dtype}")
        check_size(occ.shape, "occupancy")
        occ = np.ascontiguousarray(occ)
        occ.setflags(write=False)
        object.__setattr__(self, "occupancy", occ)
        object.__setattr__(self, "cell_size", as_cell_size(self.cell_size))
        object.__setattr__(self, "origin", as_origin(self.origin))
        for label in ("start", "goal"):
            cell = as_cell(getattr(self, label), label)
            if not all(0 <= cell[i] < occ.shape[i] for i in range(3)):
                raise MapError(f"{label} {cell} is outside the grid of shape {occ.shape}")
            if occ[cell]:
                raise MapError(f"{label} {cell} is inside an obstacle")
            object.__setattr__(self, label, cell)
        if self.start == self.goal:
            raise MapError(f"start and goal are the same cell {self.start}")

    # -- derived values -------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(s) for s in self.occupancy.shape)  # type: ignore[return-value]

    @property
    def n_cells(self) -> int:
        return int(self.occupancy.size)

    @property
    def n_free(self) -> int:
        return int(self.occupancy.size - self.occupancy.sum())

    @property
    def density(self) -> float:
        """Fraction of cells that are obstacles."""
        return float(self.occupancy.mean())

    def in_grid(self, cells: np.ndarray) -> np.ndarray:
        """Which of ``cells`` (..., 3) lie inside the grid."""
        cells = np.asarray(cells)
        return np.all((cells >= 0) & (cells < np.array(self.shape)), axis=-1)

    def is_free(self, cells: np.ndarray) -> np.ndarray:
        """Which of ``cells`` (..., 3) are inside the grid and not obstacles."""
        cells = np.asarray(cells, dtype=np.int64)
        inside = self.in_grid(cells)
        clipped = np.clip(cells, 0, np.array(self.shape) - 1)
        return inside & ~self.occupancy[clipped[..., 0], clipped[..., 1], clipped[..., 2]]

    def to_metric(self, cells: np.ndarray) -> np.ndarray:
        """Cell indices (..., 3), integer or fractional, to metric positions (metres)."""
        return np.asarray(self.origin) + (np.asarray(cells, dtype=float) + 0.5) * np.asarray(
            self.cell_size
        )

    def to_cell(self, points: np.ndarray) -> np.ndarray:
        """Metric positions (..., 3) to the index of the cell that contains them."""
        rel = (np.asarray(points, dtype=float) - np.asarray(self.origin)) / np.asarray(
            self.cell_size
        )
        return np.floor(rel).astype(np.int64)

    def reachable(self) -> np.ndarray:
        """bool (R, C, A): free cells 6-connected to the start."""
        structure = ndimage.generate_binary_structure(3, 1)
        labels, _ = ndimage.label(~self.occupancy, structure=structure)
        return labels == labels[self.start]

    def require_reachable(self) -> None:
        """Raise :class:`UnreachableGoalError` when no 6-connected path joins start and goal."""
        if not self.reachable()[self.goal]:
            raise UnreachableGoalError(
                f"goal {self.goal} is unreachable from start {self.start}: A* (6-connected) "
                "found no path through the free cells"
            )

    def replace(self, **changes: object) -> GridMap:
        """A copy with some fields changed (validated again)."""
        fields = dict(
            occupancy=self.occupancy,
            start=self.start,
            goal=self.goal,
            cell_size=self.cell_size,
            origin=self.origin,
            name=self.name,
        )
        fields.update(changes)
        return GridMap(**fields)  # type: ignore[arg-type]

    # -- I/O ------------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the public ``.npz`` format (:mod:`~uavnav.maps.npz_format`) atomically."""
        return write_npz(path, self.occupancy, self.start, self.goal, self.cell_size, self.origin)

    @classmethod
    def load(cls, path: str | os.PathLike[str], name: str | None = None) -> GridMap:
        """Read the public ``.npz`` format; every problem names the file and the key.

        Each array's header is checked (dtype, shape, size) before its data is read, so a
        huge, pickled or mistyped array is refused without being loaded."""
        path = Path(path)
        kwargs = read_npz(path)
        try:
            return cls(**kwargs, name=name or path.stem)  # type: ignore[arg-type]
        except MapError as exc:
            raise MapError(f"map file {path}: {exc}") from exc

    def describe(self) -> dict[str, object]:
        """Summary used by ``uavnav map check`` and run reports."""
        return {
            "name": self.name,
            "shape": list(self.shape),
            "cells": self.n_cells,
            "free_cells": self.n_free,
            "density": round(self.density, 4),
            "start": list(self.start),
            "goal": list(self.goal),
            "cell_size": list(self.cell_size),
            "origin": list(self.origin),
        }


class MetricGrid(NamedTuple):
    """An occupancy grid with the metric frame its source defines: what the metric readers (ROS
    maps, point clouds, meshes, OctoMaps) return before a start and goal make it a map."""

    occupancy: np.ndarray
    """bool (R, C, A), True = obstacle."""
    cell_size: tuple[float, float, float]
    """Cell edges along rows, cols, altitude (metres)."""
    origin: tuple[float, float, float]
    """Metric position of the grid corner (metres)."""
