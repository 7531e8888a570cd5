"""Redundant-waypoint truncation: the fewest (or shortest) straight segments along a grid path.

The paper truncates a learned or planned grid path to the waypoints a vehicle has to turn at. We
do it exactly: the kept waypoints are a subsequence of the path's cells (first and last included)
whose consecutive segments have line of sight, chosen by dynamic programming over the line-of-
sight relation among all the path's cells, not greedily (greedy jumps can need more waypoints).
"""

from __future__ import annotations

import numpy as np

from uavnav.errors import PathError
from uavnav.plan.line_of_sight import LineOfSight, as_occupancy, as_points


def path_length(points: object) -> float:
    """Euclidean length of the polyline through ``points`` (K, 3), in their units."""
    pts = as_points(points, "points")
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))


def merge_duplicates(points: object, tol: float = 1e-9) -> np.ndarray:
    """``points`` (K, 3) without the points closer than ``tol`` to the previous kept one; the
    first point is always kept, and the last replaces a kept point it duplicates."""
    pts = as_points(points, "points")
    if not np.isfinite(tol) or tol < 0:
        raise PathError(f"tol must be a finite distance ≥ 0, got {tol!r}")
    keep = [0]
    for i in range(1, len(pts)):
        if np.linalg.norm(pts[i] - pts[keep[-1]]) > tol:
            keep.append(i)
    if len(keep) > 1 and keep[-1] != len(pts) - 1:
        keep[-1] = len(pts) - 1  # keep the true end rather than the point just before it
    return np.asarray(points)[keep]


def as_cells(cells: object, name: str = "cells") -> np.ndarray:
    """A grid path as an int64 (K, 3) array of cell indices, K ≥ 1."""
    arr = np.asarray(cells)
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) == 0:
        raise PathError(f"{name} must be a non-empty (K, 3) array of cell indices, got {arr.shape}")
    integral = arr.dtype.kind in "iu" or (arr.dtype.kind == "f" and np.all(arr == np.round(arr)))
    if not integral:
        raise PathError(f"{name} must hold integer cell indices, got dtype {arr.dtype}")
    return arr.astype(np.int64)


def _cell(cell: np.ndarray) -> tuple[int, ...]:
    return tuple(int(v) for v in cell)


def visibility(los: LineOfSight, cells: np.ndarray, pairs: np.ndarray | None = None) -> np.ndarray:
    """bool (K, K): ``[i, j]`` for i < j when the centres of cells i and j see each other; when
    ``pairs`` (bool (K, K)) is given, only those pairs are tested and the others read False."""
    k = len(cells)
    i, j = np.triu_indices(k, 1)
    if pairs is not None:
        keep = pairs[i, j]
        i, j = i[keep], j[keep]
    seen = np.zeros((k, k), dtype=bool)
    seen[i, j] = los.visible_cells(cells[i], cells[j])
    return seen


def _checked_path(
    occupancy: np.ndarray, cells: object, clearance: float, los: LineOfSight | None
) -> tuple[LineOfSight, np.ndarray]:
    path = as_cells(cells)
    if los is None:
        los = LineOfSight(as_occupancy(occupancy), clearance)
    free = los.is_free(path)
    if not free.all():
        bad = int(np.argmin(free))
        raise PathError(
            f"path cell {bad} {_cell(path[bad])} is outside the grid {los.shape} or blocked"
            + (f" (clearance {los.clearance} cells)" if los.clearance else "")
        )
    return los, path


def _best_subsequence(seen: np.ndarray, cells: np.ndarray, fewest: bool) -> np.ndarray | None:
    """Indices of the subsequence 0…K-1 along visible pairs minimising (segments, length) when
    ``fewest``, else length alone; None when no chain of visible pairs joins the ends."""
    k = len(cells)
    hops = np.full(k, np.iinfo(np.int64).max, dtype=np.int64)
    length = np.full(k, np.inf)
    parent = np.full(k, -1, dtype=np.int64)
    hops[0], length[0] = 0, 0.0
    for j in range(1, k):
        src = np.flatnonzero(seen[:j, j] & np.isfinite(length[:j]))
        if len(src) == 0:
            continue
        cand = length[src] + np.linalg.norm(cells[src] - cells[j], axis=1)
        if fewest:
            fewest_hops = hops[src].min()
            cand = np.where(hops[src] == fewest_hops, cand, np.inf)
        best = src[int(np.argmin(cand))]
        parent[j], hops[j] = best, hops[best] + 1
        length[j] = length[best] + float(np.linalg.norm(cells[best] - cells[j]))
    if not np.isfinite(length[-1]):
        return None
    order = [k - 1]
    while order[-1] != 0:
        order.append(int(parent[order[-1]]))
    return np.array(order[::-1], dtype=np.int64)


def _chain(seen: np.ndarray, cells: np.ndarray, fewest: bool) -> np.ndarray:
    """:func:`_best_subsequence`, refusing a path whose own steps lack line of sight."""
    order = _best_subsequence(seen, cells, fewest)
    if order is None:
        k = len(cells)
        blind = int(np.flatnonzero(~seen[np.arange(k - 1), np.arange(1, k)])[0])
        raise PathError(
            f"path cells {blind} {_cell(cells[blind])} and {blind + 1} {_cell(cells[blind + 1])} "
            "have no line of sight (not adjacent, or a corner-cutting diagonal)"
        )
    return order


def prune_waypoints(
    occupancy: np.ndarray,
    cells: object,
    clearance: float = 0.0,
    *,
    los: LineOfSight | None = None,
) -> np.ndarray:
    """The fewest waypoints (M, 3) of a grid path whose straight segments stay in free space.

    A subsequence of ``cells`` (K, 3) keeping the first and last cell; among subsequences with
    the fewest segments it is the shortest. Segments are tested between cell centres against the
    obstacles inflated by ``clearance`` cells (pass ``los`` to reuse a :class:`LineOfSight`; then
    ``occupancy`` and ``clearance`` are ignored).
    """
    los, path = _checked_path(occupancy, cells, clearance, los)
    if len(path) == 1:
        return path.copy()
    return path[_chain(visibility(los, path), path, fewest=True)]


def shortest_subsequence(
    occupancy: np.ndarray,
    cells: object,
    clearance: float = 0.0,
    *,
    los: LineOfSight | None = None,
) -> np.ndarray:
    """The shortest polyline (M, 3) through a subsequence of a grid path's cells (first and last
    kept) whose segments stay in free space; the any-angle planner starts from it."""
    los, path = _checked_path(occupancy, cells, clearance, los)
    if len(path) == 1:
        return path.copy()
    return path[_chain(visibility(los, path), path, fewest=False)]


def shortest_subsequence_below(
    los: LineOfSight, cells: np.ndarray, bound: float, *, block: int = 16
) -> np.ndarray | None:
    """What :func:`shortest_subsequence` returns, but only when it is shorter than ``bound``;
    None otherwise.

    Branch and bound: the dynamic programme runs over ``block`` cells at a time, and a pair
    (i, j) is tested for line of sight only when ``best(i) + |ci − cj| + |cj − cK|`` (with the
    straight line ``|c0 − ci|`` standing in for ``best(i)`` while it is not yet known) is below
    ``bound``: no polyline through that pair could be shorter. With a tight bound most pairs are
    never tested.
    """
    los, path = _checked_path(los.blocked, cells, los.clearance, los)
    k = len(path)
    if k == 1:
        return path.copy() if bound > 0 else None
    to_start = np.linalg.norm(path - path[0], axis=1)
    to_end = np.linalg.norm(path - path[-1], axis=1)
    best = np.full(k, np.inf)
    best[0] = 0.0
    parent = np.full(k, -1, dtype=np.int64)
    for first in range(1, k, block):
        js = np.arange(first, min(k, first + block))
        known = np.where(np.arange(k) < first, best, to_start)  # lower bounds of best(i)
        i, j = np.nonzero(np.arange(k)[:, None] < js[None])  # every i < j for j in the block
        j = js[j]
        gap = np.linalg.norm(path[i] - path[j], axis=1)
        keep = known[i] + gap + to_end[j] < bound
        i, j, gap = i[keep], j[keep], gap[keep]
        seen = los.visible_cells(path[i], path[j])
        i, j, gap = i[seen], j[seen], gap[seen]
        for target in js:  # in order: best(i) of earlier cells of the block is final by now
            mine = j == target
            if not mine.any():
                continue
            cand = best[i[mine]] + gap[mine]
            pick = int(np.argmin(cand))
            if cand[pick] < best[target]:
                best[target], parent[target] = cand[pick], i[mine][pick]
    if not best[-1] < bound:
        return None
    order = [k - 1]
    while order[-1] != 0:
        order.append(int(parent[order[-1]]))
    return path[order[::-1]]
