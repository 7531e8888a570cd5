"""Start and goal as a user asks for them, and the map a source's grid becomes with them.

An end is a cell (``start``/``goal``) or a metric point (``start_m``/``goal_m``, mapped to the
cell holding it); a command line's ends override a map spec's, which override the source's own
(:meth:`Ends.over`). :func:`build_grid` makes a map of an occupancy array that carries no ends
(``.npy``, images, ROS and metric files), :func:`override_grid` puts the asked ends on a map that
has its own (presets, ``.npz``, random maps). Every problem names the source (``where``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uavnav.errors import MapError
from uavnav.maps.checks import as_cell, as_cell_size, as_origin, real_array
from uavnav.maps.grid import Cell, GridMap

Point = tuple[float, float, float]


def _cell_or_none(value: Any, name: str, where: str) -> Cell | None:
    if value is None:
        return None
    try:
        return as_cell(value, name, "3 integers [row, col, altitude]")
    except MapError as exc:
        raise MapError(f"{where}: {exc}") from None


def _point_or_none(value: Any, name: str, where: str) -> Point | None:
    if value is None:
        return None
    expected = "3 numbers [x, y, z] (metres)"
    try:
        arr = real_array(value, name, expected).astype(float)
    except (MapError, OverflowError):
        raise MapError(f"{where}: {name} must be {expected}, got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise MapError(f"{where}: {name} must be {expected}, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


class Ends:
    """Start and goal as asked: each a cell, a metric point (``*_m``), or not given."""

    def __init__(
        self,
        where: str,
        start: Any = None,
        goal: Any = None,
        start_m: Any = None,
        goal_m: Any = None,
    ) -> None:
        self.start = _cell_or_none(start, "start", where)
        self.goal = _cell_or_none(goal, "goal", where)
        self.start_m = _point_or_none(start_m, "start_m", where)
        self.goal_m = _point_or_none(goal_m, "goal_m", where)
        for label in ("start", "goal"):
            if getattr(self, label) is not None and getattr(self, f"{label}_m") is not None:
                raise MapError(f"{where}: give {label} (a cell) or {label}_m (metres), not both")

    def over(self, base: Ends) -> Ends:
        """These ends where given, ``base``'s for the others (a command line over a spec)."""
        out = Ends("")
        for label in ("start", "goal"):
            mine = (getattr(self, label), getattr(self, f"{label}_m"))
            pick = (
                mine
                if any(v is not None for v in mine)
                else (
                    getattr(base, label),
                    getattr(base, f"{label}_m"),
                )
            )
            setattr(out, label, pick[0])
            setattr(out, f"{label}_m", pick[1])
        return out

    def cells(
        self,
        occupancy: np.ndarray,
        cell_size: Any,
        origin: Any,
        where: str,
        inflate: float = 0.0,
    ) -> tuple[Cell | None, Cell | None]:
        """(start, goal) as cells of this grid: metric points mapped to the cell holding them,
        each checked to be inside the grid and free."""
        size = np.asarray(1.0 if cell_size is None else cell_size, dtype=float) * np.ones(3)
        corner = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
        shape = np.asarray(occupancy.shape)
        after = f" after inflating obstacles by {inflate:g} m" if inflate else ""
        out: list[Cell | None] = []
        for label in ("start", "goal"):
            cell, point = getattr(self, label), getattr(self, f"{label}_m")
            if point is not None:
                index = np.floor((np.asarray(point) - corner) / size).astype(np.int64)
                if np.any(index < 0) or np.any(index >= shape):
                    top = corner + shape * size
                    box = ", ".join(f"{n} [{corner[i]:g}, {top[i]:g})" for i, n in enumerate("xyz"))
                    raise MapError(
                        f"{where}: {label}_m {_show_point(point)} is outside the grid's bounds "
                        f"({box})"
                    )
                cell = (int(index[0]), int(index[1]), int(index[2]))
                if occupancy[cell]:
                    raise MapError(
                        f"{where}: {label}_m {_show_point(point)} lies in cell {cell}, inside an "
                        f"obstacle{after}"
                    )
            elif (
                cell is not None
                and inflate
                and all(0 <= c < n for c, n in zip(cell, shape, strict=False))
            ) and occupancy[cell]:
                raise MapError(f"{where}: {label} {cell} is inside an obstacle{after}")
            out.append(cell)
        return out[0], out[1]


def _show_point(point: Point) -> str:
    return "(" + ", ".join(f"{v:g}" for v in point) + ")"


def build_grid(
    occupancy: np.ndarray,
    where: str,
    name: str,
    ends: Ends,
    cell_size: Any = None,
    origin: Any = None,
    inflate: float = 0.0,
) -> GridMap:
    """``occupancy`` as a validated map with the asked ends (a source that carries none must be
    given both); every problem names ``where``. ``inflate`` (metres) says, in the error, why an
    end lies in an obstacle."""
    try:  # checked before metric start/goal use them
        cell_size = None if cell_size is None else as_cell_size(cell_size)
        origin = None if origin is None else as_origin(origin)
    except MapError as err:
        raise MapError(f"{where}: {err}") from None
    start, goal = ends.cells(occupancy, cell_size, origin, where, inflate)
    for label, cell in (("start", start), ("goal", goal)):
        if cell is None:
            raise MapError(
                f"{where} carries no {label} cell; give {label}: [row, col, altitude] or "
                f"{label}_m: [x, y, z] in a map spec YAML, or --{label} r,c,a or "
                f"--{label}-m x,y,z"
            )
    kwargs: dict[str, Any] = {"name": name}
    if cell_size is not None:
        kwargs["cell_size"] = cell_size
    if origin is not None:
        kwargs["origin"] = origin
    try:
        return GridMap(occupancy, start=start, goal=goal, **kwargs)  # type: ignore[arg-type]
    except MapError as exc:
        raise MapError(f"{where}: {exc}") from None


def override_grid(grid: GridMap, where: str, ends: Ends | None = None, **changes: Any) -> GridMap:
    """A source's own map with the fields given (those not None) and the asked ends replacing
    its own; every problem names ``where``."""
    changes = {k: v for k, v in changes.items() if v is not None}
    try:
        if changes:
            grid = grid.replace(**changes)
        if ends is not None:
            start, goal = ends.cells(grid.occupancy, grid.cell_size, grid.origin, where)
            cells = {k: v for k, v in (("start", start), ("goal", goal)) if v is not None}
            if cells:
                grid = grid.replace(**cells)
    except MapError as exc:
        raise MapError(f"{where}: {exc}") from None
    return grid
