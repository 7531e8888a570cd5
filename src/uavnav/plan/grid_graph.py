"""The free cells of a grid as a sparse graph, searched by scipy's C graph routines.

Nodes are cells (flat C-order index); an edge is a move to a neighbouring cell whose straight
segment between the two centres has line of sight, i.e. every cell of the box the move spans is
free: a face move needs its two cells, a diagonal needs all 4 or 8, so diagonals never cut
corners. Edge weights are the move lengths. Breadth-first search then gives fewest-move paths
(A* on the 6-connected grid) and Dijkstra Euclidean-shortest 26-connected paths, both several
times faster than a priority-queue search over the grid.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.sparse import csr_array
from scipy.sparse.csgraph import breadth_first_order, dijkstra

from uavnav.maps.grid import MOVES

#: The 6 face moves, in action order (+row, −row, +col, −col, +alt, −alt).
FACE_MOVES = MOVES.astype(np.int64)

#: All 26 moves to a neighbouring cell.
ALL_MOVES = np.array([m for m in itertools.product((-1, 0, 1), repeat=3) if any(m)], np.int64)


def allowed_moves(blocked: np.ndarray, moves: np.ndarray) -> np.ndarray:
    """bool (cells, moves): whether each move from each cell has line of sight (all the cells
    of the box it spans are inside the grid and free)."""
    shape = blocked.shape
    padded = np.zeros(tuple(s + 2 for s in shape), dtype=bool)  # off the grid = not free
    padded[1:-1, 1:-1, 1:-1] = ~blocked
    allowed = np.empty((len(moves), *shape), dtype=bool)
    for k, move in enumerate(moves):
        ok = allowed[k]
        ok[...] = True
        for corner in itertools.product(*[(0, int(d)) if d else (0,) for d in move]):
            ok &= padded[tuple(slice(1 + c, 1 + c + s) for c, s in zip(corner, shape, strict=True))]
    return np.ascontiguousarray(allowed.reshape(len(moves), -1).T)


def move_graph(allowed: np.ndarray, moves: np.ndarray, shape: tuple[int, ...]) -> csr_array:
    """The directed graph (CSR, one row per cell) of the allowed moves, weighted by length."""
    n = allowed.shape[0]
    source, move = np.divmod(np.flatnonzero(allowed), len(moves))
    strides = np.array([shape[1] * shape[2], shape[2], 1])
    target = (source + (moves @ strides)[move]).astype(np.int32)  # csgraph works in int32
    indptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(allowed.sum(axis=1, dtype=np.int32), out=indptr[1:])
    weight = np.linalg.norm(moves, axis=1)[move]
    return csr_array((weight, target, indptr), shape=(n, n))


def _walk_back(parent: np.ndarray, start: int, goal: int, shape: tuple[int, ...]) -> np.ndarray:
    order = [goal]
    while order[-1] != start:
        order.append(int(parent[order[-1]]))
    return np.stack(np.unravel_index(np.array(order[::-1]), shape), axis=1).astype(np.int64)


def shortest_path(
    graph: csr_array,
    shape: tuple[int, ...],
    start: tuple[int, ...],
    goal: tuple[int, ...],
    limit: float = np.inf,
) -> np.ndarray | None:
    """Cells (K, 3) of a path of least total move length (Dijkstra, which stops exploring past
    ``limit``), or None if the goal is unreachable within it."""
    s, g = (int(np.ravel_multi_index(c, shape)) for c in (start, goal))
    _, parent = dijkstra(graph, indices=s, return_predecessors=True, limit=limit)
    if s != g and parent[g] < 0:
        return None
    return _walk_back(parent, s, g, shape)


def fewest_moves_from(
    graph: csr_array, shape: tuple[int, ...], cell: tuple[int, ...]
) -> np.ndarray:
    """int (shape): the fewest moves between ``cell`` and every cell, −1 where unreachable; the
    graph's moves are symmetric, so this is also the count towards ``cell``.

    Breadth-first search lists the cells level by level and each cell's parent sits earlier in
    the list, in non-decreasing position; so each level ends where the parents of the level
    before stop, found by binary search, one per level.
    """
    source = int(np.ravel_multi_index(cell, shape))
    order, parent = breadth_first_order(graph, source, directed=True, return_predecessors=True)
    position = np.empty(graph.shape[0], dtype=np.int64)
    position[order] = np.arange(len(order))
    parent_position = position[parent[order[1:]]]  # of the cell at order position k + 1
    ends = [0]  # last order position of each level
    while ends[-1] < len(order) - 1:
        ends.append(int(np.searchsorted(parent_position, ends[-1], side="right")))
    steps = np.full(graph.shape[0], -1, dtype=np.int64)
    steps[order] = np.searchsorted(np.array(ends), np.arange(len(order)), side="left")
    return steps.reshape(shape)
