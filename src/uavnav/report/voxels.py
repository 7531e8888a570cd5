"""Obstacle surfaces: the exposed faces of occupied cells, shared by figures, GIF and viewer.

Drawing only faces between an obstacle and free space (or the grid border) keeps the obstacle
layer one polygon set, a few times smaller than drawing every cube. On big maps the faces of one
plane are merged into rectangles (:func:`merged_faces`): a wall is a handful of rectangles, not
thousands of unit squares, which is what lets a 3.5 M-cell map draw in seconds.
"""

from __future__ import annotations

import numpy as np

from uavnav.maps import GridMap

# Corner offsets of a face in its two in-plane axes, in drawing order.
_QUAD = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])

#: Faces (axis, side): the side of a cell (+1 high, -1 low) along the axis normal to the face.
SIDES = tuple((axis, side) for axis in range(3) for side in (1, -1))


def _in_plane(axis: int) -> tuple[int, int]:
    """The face's two in-plane axes (u, v), ordered so that u × v points along +axis."""
    return {0: (1, 2), 1: (2, 0), 2: (0, 1)}[axis]


def exposed_mask(occ: np.ndarray, axis: int, side: int) -> np.ndarray:
    """bool like ``occ``: the cells whose face on ``side`` along ``axis`` borders free space
    or the outside of the grid."""
    neighbour = np.zeros_like(occ)
    dst, src = [slice(None)] * 3, [slice(None)] * 3
    if side == 1:
        dst[axis], src[axis] = slice(0, -1), slice(1, None)
    else:
        dst[axis], src[axis] = slice(1, None), slice(0, -1)
    neighbour[tuple(dst)] = occ[tuple(src)]
    return occ & ~neighbour


def count_exposed(occ: np.ndarray) -> int:
    """How many unit faces :func:`exposed_faces` would draw (without building them)."""
    return sum(int(np.count_nonzero(exposed_mask(occ, a, s))) for a, s in SIDES)


def _corners(axis: int, side: int, plane, u0, u1, v0, v1) -> np.ndarray:
    """(F, 4, 3) corners of rectangles in ``plane`` spanning [u0, u1) × [v0, v1), wound so the
    normal points out of the obstacle (matplotlib shades faces by it)."""
    u, v = _in_plane(axis)
    out = np.empty((len(plane), 4, 3), dtype=np.int64)
    out[:, :, axis] = np.asarray(plane)[:, None]
    us, vs = np.stack([u0, u1, u1, u0], 1), np.stack([v0, v0, v1, v1], 1)
    if side == -1:
        us, vs = us[:, ::-1], vs[:, ::-1]
    out[:, :, u], out[:, :, v] = us, vs
    return out


def unit_faces(occ: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every exposed unit face: corners (F, 4, 3) as cell-edge indices, and the normal's axis."""
    corners, normals = [], []
    for axis, side in SIDES:
        cells = np.argwhere(exposed_mask(occ, axis, side))
        u, v = _in_plane(axis)
        plane = cells[:, axis] + (side == 1)
        corners.append(
            _corners(axis, side, plane, cells[:, u], cells[:, u] + 1, cells[:, v], cells[:, v] + 1)
        )
        normals.append(np.full(len(cells), axis))
    return np.concatenate(corners), np.concatenate(normals)


def merged_faces(occ: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The exposed faces merged into rectangles, each face covered exactly once: corners
    (F, 4, 3) as cell-edge indices, and the normal's axis.

    Per plane, faces in a row are joined into runs along v, then runs with the same ends in
    consecutive rows into rectangles; all in array operations, no Python loop over faces.
    """
    corners, normals = [], []
    for axis, side in SIDES:
        u, v = _in_plane(axis)
        mask = np.transpose(exposed_mask(occ, axis, side), (axis, u, v))
        pad = np.zeros((*mask.shape[:2], 1), dtype=bool)
        before = np.concatenate([pad, mask[:, :, :-1]], axis=2)
        after = np.concatenate([mask[:, :, 1:], pad], axis=2)
        s, i, j0 = np.nonzero(mask & ~before)  # C order: a run's start and end pair up
        j1 = np.nonzero(mask & ~after)[2] + 1
        order = np.lexsort((i, j1, j0, s))
        s, i, j0, j1 = s[order], i[order], j0[order], j1[order]
        new = np.ones(len(s), dtype=bool)
        new[1:] = (s[1:] != s[:-1]) | (j0[1:] != j0[:-1]) | (j1[1:] != j1[:-1])
        new[1:] |= i[1:] != i[:-1] + 1
        first = np.flatnonzero(new)
        last = np.append(first[1:], len(s)) - 1
        plane = s[first] + (side == 1)
        corners.append(_corners(axis, side, plane, i[first], i[last] + 1, j0[first], j1[first]))
        normals.append(np.full(len(first), axis))
    return np.concatenate(corners), np.concatenate(normals)


def exposed_faces(grid: GridMap) -> np.ndarray:
    """Quads (F, 4, 3) in metres: each face of an obstacle cell that borders free space or the
    outside of the grid."""
    corners, _ = unit_faces(grid.occupancy)
    return np.asarray(grid.origin) + corners * np.asarray(grid.cell_size)


def quad_mesh(quads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer quads (F, 4, 3) as a triangle mesh: shared vertices (V, 3), triangles (2F, 3).

    Corners are deduplicated by one integer key each, much faster than rows of floats."""
    if len(quads) == 0:
        return np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3), dtype=np.int64)
    corners = quads.reshape(-1, 3).astype(np.int64)
    size = corners.max(axis=0) + 1
    keys = (corners[:, 0] * size[1] + corners[:, 1]) * size[2] + corners[:, 2]
    unique, inverse = np.unique(keys, return_inverse=True)
    vertices = np.stack(np.unravel_index(unique, tuple(size)), axis=1)
    idx = inverse.reshape(-1, 4)
    return vertices, np.concatenate([idx[:, [0, 1, 2]], idx[:, [0, 2, 3]]])


def footprint_height(grid: GridMap) -> np.ndarray:
    """(R, C) height in metres of the top of the highest obstacle above each column; 0 if none."""
    occ = grid.occupancy
    levels = np.arange(1, occ.shape[2] + 1)
    top = np.where(occ, levels, 0).max(axis=2)
    return np.where(top > 0, top * grid.cell_size[2], 0.0)
