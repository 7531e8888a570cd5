"""Optimal 6-connected grid paths: the reference every learned path is scored against.

A learner moves one cell along an axis per step, so the fewest moves from start to goal (A* on
the 6-connected grid) fixes the best return any learner can reach. With unit move costs a
breadth-first search finds exactly such a path; scipy's C breadth-first search over the free
cells as a sparse graph (:mod:`uavnav.plan.grid_graph`) does it several times faster than
scikit-image's minimum-cost-path and orders of magnitude faster than A* in Python.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uavnav.errors import MapError, UnreachableGoalError
from uavnav.maps.grid import Cell, GridMap
from uavnav.plan.grid_graph import (
    FACE_MOVES,
    allowed_moves,
    fewest_moves_from,
    move_graph,
)
from uavnav.plan.line_of_sight import LineOfSight, as_occupancy
from uavnav.plan.waypoints import path_length, prune_waypoints

_FACE_TUPLES = [tuple(int(v) for v in move) for move in FACE_MOVES]


def _frozen(array: np.ndarray, dtype: type) -> np.ndarray:
    out = np.array(array, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class PlanResult:
    """A planned path from start to goal, in cell indices (a cell's centre is index + 0.5)."""

    planner: str
    """Which planner made it: ``astar`` or ``anyangle``."""
    cells: np.ndarray
    """int (K, 3): the path's cells, start … goal inclusive (for ``anyangle``, its vertices)."""
    waypoints: np.ndarray
    """int (M, 3): the fewest cells of the path whose straight segments stay in free space."""
    length: float = field(init=False)
    """Euclidean length of the polyline through ``cells`` (grid units)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "cells", _frozen(self.cells, np.int64))
        object.__setattr__(self, "waypoints", _frozen(self.waypoints, np.int64))
        object.__setattr__(self, "length", path_length(self.cells))

    @property
    def steps(self) -> int:
        """Moves (K − 1): for ``astar`` the optimal number, so the best return a learner can
        reach is 100 − (steps − 1); for ``anyangle`` the number of straight segments."""
        return len(self.cells) - 1

    @property
    def pruned_length(self) -> float:
        """Euclidean length of the polyline through ``waypoints`` (grid units)."""
        return path_length(self.waypoints)

    def to_json(self) -> dict[str, object]:
        """``{"steps", "length", "waypoints"}``, the record run folders store as a reference."""
        return {
            "steps": self.steps,
            "length": round(self.length, 6),
            "waypoints": self.waypoints.tolist(),
        }


def check_endpoints(grid: GridMap, los: LineOfSight) -> None:
    """Refuse a start or goal that the clearance around obstacles swallows."""
    for label in ("start", "goal"):
        cell = getattr(grid, label)
        if los.blocked[cell]:
            raise MapError(
                f"{label} {cell} lies within the clearance of {los.clearance} cells of an "
                "obstacle; lower the clearance"
            )


def _straightest_descent(steps: np.ndarray, start: Cell, goal: Cell) -> np.ndarray:
    """Walk from ``goal`` down the step field to ``start``, each step to the neighbour one move
    nearer the start that lies closest to the straight segment start–goal (the first in action
    order on ties). Plain Python: a few hundred steps of six tiny candidates each."""
    shape = steps.shape
    dr, dc, da = (goal[i] - start[i] for i in range(3))
    span = float(dr * dr + dc * dc + da * da)

    def off_line(cell: Cell) -> float:
        r, c, a = (cell[i] - start[i] for i in range(3))
        t = min(1.0, max(0.0, (r * dr + c * dc + a * da) / span))
        return (r - t * dr) ** 2 + (c - t * dc) ** 2 + (a - t * da) ** 2

    path = [goal]
    for left in range(steps.item(goal) - 1, -1, -1):
        here = path[-1]
        best: Cell | None = None
        best_off = np.inf
        for move in _FACE_TUPLES:
            cell = (here[0] + move[0], here[1] + move[1], here[2] + move[2])
            inside = all(0 <= cell[i] < shape[i] for i in range(3))
            if inside and steps.item(cell) == left and off_line(cell) < best_off:
                best, best_off = cell, off_line(cell)
        assert best is not None  # a cell at distance left + 1 has a neighbour at distance left
        path.append(best)
    return np.array(path[::-1], dtype=np.int64)


def grid_path(grid: GridMap, los: LineOfSight, face_moves: np.ndarray | None = None) -> np.ndarray:
    """The cells (K, 3) of a fewest-moves 6-connected path avoiding ``los.blocked``.

    Of all the fewest-moves paths it takes, walking back from the goal, the step that stays
    closest to the straight segment start–goal: a staircase along the straight line wherever
    the obstacles allow, so its pruned waypoints are few and its pruned length short (an
    arbitrary optimal path can wander along the axes and prune to a much longer polyline).
    ``face_moves`` is :func:`~uavnav.plan.grid_graph.allowed_moves` for the face moves, when the
    caller already has it.
    """
    check_endpoints(grid, los)
    if face_moves is None:
        face_moves = allowed_moves(los.blocked, FACE_MOVES)
    graph = move_graph(face_moves, FACE_MOVES, grid.shape)
    steps = fewest_moves_from(graph, grid.shape, grid.start)
    if steps[grid.goal] < 0:
        where = f" with a clearance of {los.clearance} cells" if los.clearance else ""
        raise UnreachableGoalError(
            f"A* found no path from start {grid.start} to goal {grid.goal}{where}: no "
            "6-connected chain of free cells joins them"
        )
    return _straightest_descent(steps, grid.start, grid.goal)


def astar(grid: GridMap, clearance: float = 0.0) -> PlanResult:
    """An optimal 6-connected path from ``grid.start`` to ``grid.goal`` and its pruned waypoints.

    ``clearance`` (cells) keeps the path's cells and the pruned segments that far from obstacles;
    with the default 0 the step count is the true optimum.
    """
    los = LineOfSight(grid.occupancy, clearance)
    cells = grid_path(grid, los)
    return PlanResult("astar", cells, prune_waypoints(grid.occupancy, cells, los=los))


def distance_field(occupancy: np.ndarray, goal: object) -> np.ndarray:
    """int (R, C, A): the fewest 6-connected moves from every cell to ``goal``, −1 where the goal
    cannot be reached (obstacles included). Learners score their greedy paths with it."""
    occ = as_occupancy(occupancy)
    cell = np.asarray(goal)
    if cell.shape != (3,) or cell.dtype.kind not in "iu":
        raise MapError(f"goal must be 3 integers (row, col, altitude), got {goal!r}")
    target = tuple(int(v) for v in cell)
    if not all(0 <= target[i] < occ.shape[i] for i in range(3)):
        raise MapError(f"goal {target} is outside the grid of shape {occ.shape}")
    if occ[target]:
        raise MapError(f"goal {target} is inside an obstacle")
    graph = move_graph(allowed_moves(occ, FACE_MOVES), FACE_MOVES, occ.shape)
    return fewest_moves_from(graph, occ.shape, target)
