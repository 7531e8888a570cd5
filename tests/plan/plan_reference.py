"""Brute-force references the planner tests compare against (slow, obviously correct)."""

from __future__ import annotations

import itertools
from collections import deque

import numpy as np

from uavnav.maps.grid import MOVES, GridMap

TIE = 1e-9


def random_grid(rng: np.random.Generator, shape=(12, 12, 8), density=0.25) -> GridMap:
    """A random voxel map with free, distinct start and goal (reachability not guaranteed)."""
    occ = rng.random(shape) < density
    free = np.argwhere(~occ)
    start, goal = free[rng.choice(len(free), size=2, replace=False)]
    return GridMap(occ, start=tuple(start), goal=tuple(goal), name="random")


def bfs_steps(occupancy: np.ndarray, source: tuple[int, int, int]) -> np.ndarray:
    """Fewest 6-connected moves from ``source`` to every cell by a plain queue (−1 unreachable)."""
    dist = np.full(occupancy.shape, -1, dtype=np.int64)
    dist[source] = 0
    queue = deque([source])
    while queue:
        cell = queue.popleft()
        for move in MOVES:
            nxt = tuple(int(v) for v in np.add(cell, move))
            inside = all(0 <= nxt[i] < occupancy.shape[i] for i in range(3))
            if inside and not occupancy[nxt] and dist[nxt] < 0:
                dist[nxt] = dist[cell] + 1
                queue.append(nxt)
    return dist


def cells_around(point: np.ndarray) -> list[tuple[int, int, int]]:
    """The cells whose closed box contains ``point`` (both sides of a plane it lies on)."""
    options = []
    for x in point:
        k = round(float(x))
        options.append((k - 1, k) if abs(x - k) <= TIE else (int(np.floor(x)),))
    return list(itertools.product(*options))


def sampled_cells(p0, p1, spacing: float = 0.01) -> set[tuple[int, int, int]]:
    """Cells touched by points every ``spacing`` cells along p0→p1 (tie convention included)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    n = max(2, int(np.ceil(np.linalg.norm(p1 - p0) / spacing)) + 1)
    out: set[tuple[int, int, int]] = set()
    for t in np.linspace(0.0, 1.0, n):
        out.update(cells_around(p0 + t * (p1 - p0)))
    return out


def entry_parameter(p0, p1, cell) -> float | None:
    """Where (t in [0, 1]) the segment p0→p1 first meets the closed box of ``cell``, by the slab
    test (up to the tie tolerance); None when it misses the box."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    t0, t1 = 0.0, 1.0
    for i in range(3):
        if abs(d[i]) < 1e-15:
            if not (cell[i] - TIE <= p0[i] <= cell[i] + 1 + TIE):
                return None
            continue
        a = (cell[i] - TIE - p0[i]) / d[i]
        b = (cell[i] + 1 + TIE - p0[i]) / d[i]
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return t0 if t0 <= t1 else None


def touched_cells(p0, p1) -> set[tuple[int, int, int]]:
    """Every cell whose closed box meets the segment p0→p1: the slab test on each candidate cell
    of the bounding box."""
    lo = np.floor(np.minimum(p0, p1)).astype(int) - 1
    hi = np.floor(np.maximum(p0, p1)).astype(int) + 1
    return {
        cell
        for cell in itertools.product(*[range(a, b + 1) for a, b in zip(lo, hi, strict=True)])
        if entry_parameter(p0, p1, cell) is not None
    }


def segment_is_clear(occupancy: np.ndarray, c0, c1, spacing: float = 0.01) -> bool:
    """Dense check of the segment between two cell centres: no sampled point touches an
    obstacle or leaves the grid."""
    for cell in sampled_cells(np.asarray(c0) + 0.5, np.asarray(c1) + 0.5, spacing):
        if not all(0 <= cell[i] < occupancy.shape[i] for i in range(3)) or occupancy[cell]:
            return False
    return True


def visibility_graph_length(occupancy: np.ndarray, start, goal, visible) -> float:
    """Shortest path length over all free cell centres joined by visible segments (the exact
    optimum among paths whose vertices are cell centres); ``visible(a, b)`` tests many pairs."""
    from scipy.sparse import coo_array
    from scipy.sparse.csgraph import dijkstra

    free = np.argwhere(~occupancy)
    index = {tuple(c): i for i, c in enumerate(free)}
    i, j = np.triu_indices(len(free), 1)
    ok = visible(free[i], free[j])
    w = np.linalg.norm(free[i[ok]] - free[j[ok]], axis=1)
    graph = coo_array((w, (i[ok], j[ok])), shape=(len(free),) * 2).tocsr()
    dist = dijkstra(graph, directed=False, indices=index[tuple(start)])
    return float(dist[index[tuple(goal)]])


def theta_star_length(grid: GridMap, visible) -> float:
    """Path length of basic Theta* (Nash et al. 2007) on the 26-connected grid, with the
    line-of-sight test ``visible(a, b)`` (cell indices) for both moves and parent shortcuts."""
    import heapq

    moves = [m for m in itertools.product((-1, 0, 1), repeat=3) if any(m)]
    start, goal = grid.start, grid.goal

    def dist(a, b) -> float:
        return float(np.linalg.norm(np.subtract(a, b)))

    cost = {start: 0.0}
    parent = {start: start}
    frontier = [(dist(start, goal), start)]
    closed = set()
    while frontier:
        _, u = heapq.heappop(frontier)
        if u in closed:
            continue
        if u == goal:
            return cost[u]
        closed.add(u)
        for m in moves:
            v = (u[0] + m[0], u[1] + m[1], u[2] + m[2])
            if v in closed or not grid.is_free(np.array(v)) or not visible(u, v):
                continue
            p = parent[u]
            through = p if visible(p, v) else u
            via = cost[through] + dist(through, v)
            if via < cost.get(v, np.inf):
                cost[v], parent[v] = via, through
                heapq.heappush(frontier, (via + dist(v, goal), v))
    return float("inf")
