"""Obstacle surfaces: the exposed faces of occupied cells, shared by figures, GIF and viewer.

Drawing only faces between an obstacle and free space (or the grid border) keeps the obstacle
layer one merged polygon set, a few times smaller than drawing every cube.
"""

from __future__ import annotations

import numpy as np

from uavnav.maps import GridMap

# Corner offsets of a face in its two in-plane axes, in drawing order.
_QUAD = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])


def exposed_faces(grid: GridMap) -> np.ndarray:
    """Quads (F, 4, 3) in metres: each face of an obstacle cell that borders free space or the
    outside of the grid."""
    occ = grid.occupancy
    quads = []
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        for step in (1, -1):
            neighbour = np.zeros_like(occ)
            if step == 1:
                sl_dst = [slice(None)] * 3
                sl_src = [slice(None)] * 3
                sl_dst[axis], sl_src[axis] = slice(0, -1), slice(1, None)
            else:
                sl_dst = [slice(None)] * 3
                sl_src = [slice(None)] * 3
                sl_dst[axis], sl_src[axis] = slice(1, None), slice(0, -1)
            neighbour[tuple(sl_dst)] = occ[tuple(sl_src)]
            cells = np.argwhere(occ & ~neighbour)
            if len(cells) == 0:
                continue
            corners = np.repeat(cells[:, None, :], 4, axis=1).astype(float)
            corners[:, :, axis] += 1 if step == 1 else 0
            corners[:, :, u] += _QUAD[:, 0]
            corners[:, :, v] += _QUAD[:, 1]
            quads.append(corners)
    if not quads:
        return np.zeros((0, 4, 3))
    cells_corners = np.concatenate(quads)
    return np.asarray(grid.origin) + cells_corners * np.asarray(grid.cell_size)


def face_mesh(grid: GridMap) -> tuple[np.ndarray, np.ndarray]:
    """The exposed faces as a triangle mesh: vertices (V, 3) in metres, triangles (T, 3)."""
    quads = exposed_faces(grid)
    if len(quads) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    vertices, inverse = np.unique(np.round(quads.reshape(-1, 3), 9), axis=0, return_inverse=True)
    idx = inverse.reshape(-1, 4)
    triangles = np.concatenate([idx[:, [0, 1, 2]], idx[:, [0, 2, 3]]])
    return vertices, triangles


def footprint_height(grid: GridMap) -> np.ndarray:
    """(R, C) height in metres of the top of the highest obstacle above each column; 0 if none."""
    occ = grid.occupancy
    levels = np.arange(1, occ.shape[2] + 1)
    top = np.where(occ, levels, 0).max(axis=2)
    return np.where(top > 0, top * grid.cell_size[2], 0.0)
