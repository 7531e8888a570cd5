"""Any-angle shortest paths: straight segments between cell centres, at any heading.

Theta* in pure Python over a 100k-cell grid takes seconds, so we get the same kind of path from
C-backed searches plus vectorised line-of-sight work:

1. guide paths: the 6-connected A* path, and the shortest 26-connected path whose diagonal moves
   cut no corner (scipy's C Dijkstra over the sparse graph of :mod:`uavnav.plan.grid_graph`),
   searched within a few cells of the A* path;
2. for each guide, the shortest polyline through a subsequence of its cells whose segments have
   line of sight (exact dynamic programming over all pairs);
3. string pulling: every interior vertex moves to whichever of its 26 neighbour cells shortens
   the path while both its segments keep line of sight (alternating odd/even vertices, so moves
   never conflict), and vertices that became redundant are dropped, until nothing improves.

The result is never longer than the pruned A* path (the A* guide's shortest subsequence is no
longer than it, and step 3 only shortens), and its vertices are cell indices joined by segments
with line of sight.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from uavnav.maps.grid import GridMap
from uavnav.plan.astar import PlanResult, grid_path
from uavnav.plan.grid_graph import ALL_MOVES, allowed_moves, move_graph, shortest_path
from uavnav.plan.line_of_sight import LineOfSight
from uavnav.plan.waypoints import (
    merge_duplicates,
    path_length,
    shortest_subsequence,
    shortest_subsequence_below,
)

#: Half-width (cells, Chebyshev) of the corridor around the A* path that the 26-connected guide
#: is searched in: on the benchmark maps 6 gives the same paths as the whole grid in half the time.
_CORRIDOR = 6

#: Rounds of string pulling; each round moves every vertex by at most one cell.
_MAX_ROUNDS = 200

#: Shortening below this (grid units) does not count as an improvement.
_GAIN = 1e-9


def _segment_lengths(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.linalg.norm(b - a, axis=-1)


def _pull_strings(los: LineOfSight, vertices: np.ndarray) -> np.ndarray:
    """Shorten a visible polyline by moving vertices one cell at a time (see module docstring)."""
    v = vertices.copy()
    for _ in range(_MAX_ROUNDS):
        moved = False
        for parity in (1, 2):
            idx = np.arange(parity, len(v) - 1, 2)
            if len(idx) == 0:
                continue
            prev, nxt = v[idx - 1][:, None], v[idx + 1][:, None]
            now = _segment_lengths(prev[:, 0], v[idx]) + _segment_lengths(v[idx], nxt[:, 0])
            cand = v[idx][:, None] + ALL_MOVES[None]
            new = _segment_lengths(prev, cand) + _segment_lengths(cand, nxt)
            try_it = (new < now[:, None] - _GAIN) & los.is_free(cand)
            row, col = np.nonzero(try_it)
            if len(row) == 0:
                continue
            c = cand[row, col]
            ok = los.visible_cells(v[idx - 1][row], c) & los.visible_cells(c, v[idx + 1][row])
            score = np.full(new.shape, np.inf)
            score[row[ok], col[ok]] = new[row[ok], col[ok]]
            best = np.argmin(score, axis=1)
            take = np.isfinite(score[np.arange(len(idx)), best])
            if take.any():
                v[idx[take]] = cand[np.flatnonzero(take), best[take]]
                moved = True
        if not moved:
            break
        v = merge_duplicates(v, tol=0.0)
        v = shortest_subsequence(los.blocked, v, los=los)
    return v


def anyangle(grid: GridMap, clearance: float = 0.0) -> PlanResult:
    """An any-angle path from ``grid.start`` to ``grid.goal``: straight segments between cell
    centres that keep ``clearance`` cells from obstacles, shortened as the module docstring says.

    ``cells`` and ``waypoints`` are both its vertices; ``steps`` counts its segments and
    ``length`` is in grid units.
    """
    los = LineOfSight(grid.occupancy, clearance)
    straight = grid_path(grid, los)  # raises when the goal is unreachable
    # The 26-connected guide is searched in a corridor around the A* path (which keeps to the
    # straight line where it can); the A* path lies in it and is a 26-connected path too, so
    # the search can also stop at its length.
    on_path = np.zeros(grid.shape, dtype=bool)
    on_path[tuple(straight.T)] = True
    corridor = ndimage.maximum_filter(on_path, size=2 * _CORRIDOR + 1)
    moves = allowed_moves(los.blocked | ~corridor, ALL_MOVES)
    graph = move_graph(moves, ALL_MOVES, grid.shape)
    diagonal = shortest_path(graph, grid.shape, grid.start, grid.goal, limit=len(straight) + 1e-6)
    if diagonal is None:  # cannot happen (the A* path is in the graph); stay safe regardless
        diagonal = straight
    # The 26-connected guide nearly always wins. The A* guide's shortest subsequence is sought
    # only below that length (branch and bound rules out most pairs unseen); when one exists it
    # is pulled too. Either way the result never exceeds the pruned A* path.
    best = _pull_strings(los, shortest_subsequence(los.blocked, diagonal, los=los))
    via_astar = shortest_subsequence_below(los, straight, path_length(best))
    if via_astar is not None:
        via_astar = _pull_strings(los, via_astar)
        if path_length(via_astar) < path_length(best) - _GAIN:
            best = via_astar
    return PlanResult("anyangle", best, best)
