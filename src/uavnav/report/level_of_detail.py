"""How much of a map's obstacle surface a picture draws: a face budget, met by merging faces and,
past that, by drawing coarser cells.

A picture costs time (and, in the HTML viewer, bytes) per polygon. Small maps are drawn face by
face, as they always were; a map with more exposed faces than the budget gets its faces merged
into rectangles; one with still too many is max-pooled into k×k×k blocks (a block is an obstacle
if any of its cells is, so coarsening may thicken obstacles but never hides one) and the picture
says so ("drawn at 4× coarser cells").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavnav.maps import GridMap
from uavnav.report.voxels import count_exposed, merged_faces, unit_faces

#: Largest coarsening tried; past it the budget is left unmet rather than the map unreadable.
MAX_COARSENING = 16


def max_pool(occ: np.ndarray, k: int) -> np.ndarray:
    """bool (⌈R/k⌉, ⌈C/k⌉, ⌈A/k⌉): a block is occupied iff any of its cells is (a partial
    block at the far edge holds the cells that are there)."""
    if k == 1:
        return occ
    padded_shape = [-(-n // k) * k for n in occ.shape]
    padded = np.zeros(padded_shape, dtype=bool)
    padded[: occ.shape[0], : occ.shape[1], : occ.shape[2]] = occ
    R, C, A = (n // k for n in padded_shape)
    return padded.reshape(R, k, C, k, A, k).any(axis=(1, 3, 5))


@dataclass(frozen=True)
class ObstacleSurface:
    """The faces a picture draws, as corners on the map's cell edges (so fractions of the grid
    never appear), with the detail they were drawn at."""

    corners: np.ndarray
    """int (F, 4, 3): each face's corners as cell-edge indices (0..R, 0..C, 0..A)."""
    normal_axis: np.ndarray
    """int (F,): the axis each face is normal to (0 row/x, 1 col/y, 2 altitude/z)."""
    coarsening: int
    """1: the map's own cells; k: k×k×k blocks (max-pooled)."""
    merged: bool
    """Whether faces of a plane were merged into rectangles."""

    def metric(self, grid: GridMap) -> np.ndarray:
        """(F, 4, 3) corners in metres."""
        return np.asarray(grid.origin) + self.corners * np.asarray(grid.cell_size)

    def note(self) -> str:
        """What the title says about the detail ('' at full detail)."""
        return f"drawn at {self.coarsening}× coarser cells" if self.coarsening > 1 else ""


def obstacle_surface(grid: GridMap, max_faces: int) -> ObstacleSurface:
    """The map's exposed faces within ``max_faces``: unit faces if they fit, else merged ones,
    else merged faces of the map max-pooled by the smallest k that fits."""
    occ = grid.occupancy
    if count_exposed(occ) <= max_faces:
        return ObstacleSurface(*unit_faces(occ), coarsening=1, merged=False)
    shape = np.asarray(occ.shape)
    for k in range(1, MAX_COARSENING + 1):
        corners, normals = merged_faces(max_pool(occ, k))
        if len(corners) <= max_faces or k == MAX_COARSENING:
            break
    corners = np.minimum(corners * k, shape)  # block edges to cell edges, the last one clipped
    return ObstacleSurface(corners, normals, coarsening=k, merged=True)
