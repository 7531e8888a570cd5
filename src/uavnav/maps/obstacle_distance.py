"""Exact metric distance from points to a grid's obstacle cells, each cell an axis-aligned box.

A flight's clearance is the distance from the vehicle to the nearest obstacle *box* (not to its
centre), at any cell size, anisotropic cells included. :class:`ObstacleDistance` answers it
exactly with a k-d tree of the centres of the *surface* cells only: for a point outside the
obstacles the nearest point of their union lies on a face between an obstacle cell and a free
cell (or on the grid's outer face), so interior cells never matter, and a 3.5 M-cell map keeps a
tree of its walls' skins, not of its volume. A box is at least (centre distance − half its
diagonal) away and at most its box distance, so once the k-th nearest centre is that far beyond
the best box found among the k nearest, no other box can be nearer: the query doubles k until
every point is settled, and stops early at ``upto`` when only "is it at least this far?"
matters. A Euclidean distance transform at the grid's resolution would instead give centre-to-
centre distances on the lattice (not point-to-box), need an array the size of the grid and still
need an exact step for points between cell centres.
"""

from __future__ import annotations

import weakref

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from uavnav.maps.grid import GridMap

#: Nearest centres asked for first; doubled for the points the bound leaves unsettled.
_FIRST_K = 8
#: Points measured per round (bounds the temporary arrays to a few tens of MB).
_CHUNK = 1 << 15

_CACHE: weakref.WeakKeyDictionary[GridMap, ObstacleDistance] = weakref.WeakKeyDictionary()


def surface_cells(occupancy: np.ndarray) -> np.ndarray:
    """int (S, 3): obstacle cells with a free 6-neighbour or on the grid's border, the only
    cells that can be nearest to a point outside the obstacles."""
    structure = ndimage.generate_binary_structure(3, 1)
    interior = ndimage.binary_erosion(occupancy, structure, border_value=0)
    return np.argwhere(occupancy & ~interior)


class ObstacleDistance:
    """Distances (m) from metric points to one grid's obstacle boxes; build once per grid with
    :meth:`of`, then query many points."""

    def __init__(self, grid: GridMap) -> None:
        self.grid = grid
        self._cell = np.asarray(grid.cell_size, dtype=float)
        self._origin = np.asarray(grid.origin, dtype=float)
        self._top = self._origin + np.array(grid.shape) * self._cell
        cells = surface_cells(grid.occupancy)
        self._lo = self._origin + cells * self._cell
        self._reach = 0.5 * float(np.linalg.norm(self._cell))  # half a box's diagonal
        self._tree = cKDTree(self._lo + 0.5 * self._cell) if len(cells) else None

    @classmethod
    def of(cls, grid: GridMap) -> ObstacleDistance:
        """The distance queries of ``grid``, built on first use and kept while the grid lives."""
        found = _CACHE.get(grid)
        if found is None:
            found = _CACHE[grid] = cls(grid)
        return found

    def to_obstacles(self, points: np.ndarray, upto: float = np.inf) -> np.ndarray:
        """(n,) distance from each point (n, 3) to the nearest obstacle box, exact below
        ``upto`` and ``upto`` where it is farther; 0 inside or on an obstacle, inf (or
        ``upto``) on a map without any."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        out = np.full(len(points), float(upto))
        if self._tree is None:
            return out
        for start in range(0, len(points), _CHUNK):
            part = slice(start, start + _CHUNK)
            out[part] = self._settle(points[part], float(upto))
        home = self.grid.to_cell(points)  # a point deep in a thick wall is far from its skin
        inside = self.grid.in_grid(home) & ~self.grid.is_free(home)
        out[inside] = 0.0
        return out

    def _settle(self, points: np.ndarray, upto: float) -> np.ndarray:
        assert self._tree is not None
        best = np.full(len(points), upto)
        pending = np.arange(len(points))
        k = _FIRST_K
        total = len(self._lo)
        while len(pending):
            k = min(k, total)
            # Centres beyond upto + reach hold no box nearer than upto: the tree skips them.
            dist, which = self._tree.query(
                points[pending], k=k, distance_upper_bound=upto + self._reach
            )
            dist, which = dist.reshape(len(pending), k), which.reshape(len(pending), k)
            found = which < total
            lo = self._lo[np.where(found, which, 0)]
            p = points[pending][:, None, :]
            gap = np.maximum(np.maximum(lo - p, 0.0), p - (lo + self._cell))
            d = np.where(found, np.sqrt(np.einsum("nkc,nkc->nk", gap, gap)), np.inf)
            best[pending] = np.minimum(best[pending], d.min(axis=1))
            # Settled: fewer than k centres in range (all seen), or the k-th is too far to hold
            # a nearer box than the best found.
            settled = ~found[:, -1] | (dist[:, -1] - self._reach >= best[pending]) | (k == total)
            pending = pending[~settled]
            k *= 2
        return best

    def to_boundary(self, points: np.ndarray) -> np.ndarray:
        """(n,) distance from each point to the outside of the grid (negative outside it)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        return np.min(np.minimum(points - self._origin, self._top - points), axis=1)

    def clearance(self, points: np.ndarray, upto: float = np.inf) -> np.ndarray:
        """(n,) distance to the nearest obstacle box or the grid's outside, whichever is nearer
        (min with ``upto``); 0 inside an obstacle, negative outside the grid."""
        boundary = self.to_boundary(points)
        return np.minimum(self.to_obstacles(points, upto), boundary)
