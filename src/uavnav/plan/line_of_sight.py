"""Exact 3D line of sight on a voxel grid, conservative at ties.

Points are in *cell coordinates*: cell ``(r, c, a)`` covers ``[r, r+1) × [c, c+1) × [a, a+1)``, so
a cell's centre is its index + 0.5; functions that take cell *indices* use their centres. A
segment *traverses* every cell whose closed box it touches: where it passes exactly through a
face, an edge or a corner, every cell sharing it counts. So a diagonal that slips between two
obstacles meeting at an edge is blocked, while a 6-connected step between free cells is always
visible. Cells outside the grid count as blocked.

The traversal is Amanatides–Woo's, written for many segments at once: the set of cells a segment
touches changes only where it crosses a grid plane, so the closed cells around its two end points
and around each plane crossing are exactly the cells it traverses. A coordinate within
:data:`TIE_TOLERANCE` of an integer counts as lying on that plane (a tie), which errs on the side
of "blocked".
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from uavnav.errors import ConfigError, MapError, PathError

#: A coordinate this close to an integer (in cells) lies on the grid plane: the cells on both
#: sides count as traversed.
TIE_TOLERANCE = 1e-9

#: Plane crossings evaluated per vectorised round (bounds the temporary memory to ~100 MB).
_CHUNK_POINTS = 1 << 20
#: Segments walked together; cells walked per segment in the first round.
_BLOCK_SEGMENTS = 1 << 16
_FIRST_STRETCH = 2.0

#: The 8 offsets {-1, 0}³ from a point's base cell to the cells around it.
_AROUND = -np.array([[(p >> axis) & 1 for axis in range(3)] for p in range(8)], dtype=np.int64)


def as_occupancy(occupancy: object) -> np.ndarray:
    """The occupancy as a bool (R, C, A) array, or a MapError saying what was wrong."""
    occ = np.asarray(occupancy)
    if occ.ndim != 3:
        raise MapError(
            f"occupancy must be a 3D array (rows, cols, altitudes), got shape {occ.shape}"
        )
    if occ.dtype != np.bool_:
        raise MapError(f"occupancy must be boolean (True = obstacle), got dtype {occ.dtype}")
    return occ


def check_clearance(clearance: object) -> float:
    """The clearance as a float ≥ 0 (cells), or a ConfigError."""
    try:
        value = float(clearance)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"clearance must be a number of cells ≥ 0, got {clearance!r}") from None
    if not math.isfinite(value) or value < 0:
        raise ConfigError(f"clearance must be a finite number of cells ≥ 0, got {clearance!r}")
    return value


def as_points(value: object, name: str) -> np.ndarray:
    """Points in cell coordinates as a float (N, 3) array (one point gives N = 1)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise PathError(f"{name} must be numbers of shape (3,) or (N, 3), got {value!r}") from None
    if arr.ndim == 1:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise PathError(f"{name} must have shape (3,) or (N, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise PathError(f"{name} must be finite (cell coordinates), got {value!r}")
    return arr


def inflate(occupancy: np.ndarray, clearance: float) -> np.ndarray:
    """Obstacles grown by a Euclidean clearance (cells): a free cell whose centre lies within
    ``clearance`` of an obstacle cell's centre becomes blocked. The grid border is not an
    obstacle, so it does not inflate."""
    occ = as_occupancy(occupancy)
    clearance = check_clearance(clearance)
    if clearance < 1.0 or not occ.any():  # the nearest obstacle centre is ≥ 1 cell away
        return occ.copy()
    distance = ndimage.distance_transform_edt(~occ)
    return occ | (distance <= clearance)


def _crossings(
    p0: np.ndarray,
    p1: np.ndarray,
    with_start: np.ndarray | bool = True,
    with_end: np.ndarray | bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grid-plane crossings of segments p0[n]→p1[n], with their start and end points where
    ``with_start`` / ``with_end`` (bool, or bool per segment) say so.

    Returns ``points (P, 3)``, ``segment (P,)`` (which segment each belongs to) and ``t (P,)`` (its
    parameter along the segment, 0 at p0, 1 at p1). The crossed coordinate is set to its integer
    exactly, so only the other coordinates can suffer rounding.
    """
    n = len(p0)
    delta = p1 - p0
    first = np.floor(np.minimum(p0, p1)) + 1.0  # first integer plane strictly above the lower end
    count = np.maximum(np.ceil(np.maximum(p0, p1)) - first, 0).astype(np.int64).ravel()
    total = int(count.sum())
    group = np.repeat(np.arange(3 * n), count)
    offset = np.arange(total) - np.repeat(np.cumsum(count) - count, count)
    plane = first.ravel()[group] + offset
    seg, axis = np.divmod(group, 3)
    t = (plane - p0.ravel()[group]) / delta.ravel()[group]
    points = p0[seg] + t[:, None] * delta[seg]
    points[np.arange(total), axis] = plane
    starts = np.flatnonzero(np.broadcast_to(with_start, (n,)))
    ends = np.flatnonzero(np.broadcast_to(with_end, (n,)))
    return (
        np.concatenate([p0[starts], p1[ends], points]),
        np.concatenate([starts, ends, seg]),
        np.concatenate([np.zeros(len(starts)), np.ones(len(ends)), t]),
    )


def _base_and_ties(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each point, the cell holding it and which coordinates lie on a plane (ties, within
    :data:`TIE_TOLERANCE`); along a tie axis the point also touches the cell below the base one,
    and the base is the cell above the plane."""
    shifted = points + TIE_TOLERANCE
    base = np.floor(shifted)
    tie = shifted - base <= 2.0 * TIE_TOLERANCE
    return base.astype(np.int64), tie


def traversed_cells(p0: object, p1: object) -> np.ndarray:
    """Every cell (K, 3) whose closed box the segment p0→p1 touches, in order along it.

    p0 and p1 are points in cell coordinates (a cell's centre is index + 0.5). Cells at the same
    crossing (a tie) are ordered by how far along the segment their centres lie.
    """
    a = as_points(p0, "p0")
    b = as_points(p1, "p1")
    if len(a) != 1 or len(b) != 1:
        raise PathError(f"p0 and p1 must be single points (3,), got {a.shape} and {b.shape}")
    points, _, t = _crossings(a, b)
    base, tie = _base_and_ties(points)
    around = np.all((_AROUND[None] == 0) | tie[:, None, :], axis=2)  # (P, 8)
    cells = (base[:, None, :] + _AROUND[None])[around]
    when = np.repeat(t, around.sum(axis=1))
    along = (cells + 0.5 - a[0]) @ (b[0] - a[0])
    cells = cells[np.lexsort((along, when))]
    _, first = np.unique(cells, axis=0, return_index=True)
    return cells[np.sort(first)]


class LineOfSight:
    """Line-of-sight queries on one grid, built once and answering many segments fast.

    Construction inflates the obstacles by ``clearance`` (cells, Euclidean; see :func:`inflate`)
    and tabulates, for every cell and each of the 8 ways a point can lie on grid planes, whether a
    cell around such a point is blocked. A query then costs one table look-up per plane crossing.
    """

    def __init__(self, occupancy: np.ndarray, clearance: float = 0.0) -> None:
        self.clearance = check_clearance(clearance)
        blocked = inflate(occupancy, self.clearance)
        blocked.setflags(write=False)
        self.blocked = blocked
        """bool (R, C, A): the obstacles after inflation by the clearance."""
        padded = np.ones(tuple(s + 2 for s in blocked.shape), dtype=bool)
        padded[1:-1, 1:-1, 1:-1] = blocked
        table = np.zeros(padded.shape, dtype=np.uint8)
        for pattern in range(8):
            around = padded
            for axis in range(3):
                if (pattern >> axis) & 1:
                    below = np.ones_like(around)  # out of the table = blocked
                    dst = [slice(None)] * 3
                    src = [slice(None)] * 3
                    dst[axis], src[axis] = slice(1, None), slice(None, -1)
                    below[tuple(dst)] = around[tuple(src)]
                    around = around | below
            table |= around.astype(np.uint8) << pattern
        self._table = table.ravel()
        self._top = np.array(padded.shape, dtype=np.int64) - 1
        self._strides = np.array([padded.shape[1] * padded.shape[2], padded.shape[2], 1])

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(s) for s in self.blocked.shape)  # type: ignore[return-value]

    def is_free(self, cells: np.ndarray) -> np.ndarray:
        """Which cell indices (..., 3) are inside the grid and not blocked (after inflation)."""
        cells = np.asarray(cells, dtype=np.int64)
        padded = np.clip(cells + 1, 0, self._top)
        return (self._table[padded @ self._strides] & 1) == 0

    def _blocked_points(self, points: np.ndarray) -> np.ndarray:
        base, tie = _base_and_ties(points)
        base += 1
        np.clip(base, 0, self._top, out=base)
        index = base[:, 0] * self._strides[0] + base[:, 1] * self._strides[1] + base[:, 2]
        ties = tie.view(np.uint8)
        pattern = ties[:, 0] | (ties[:, 1] << 1) | (ties[:, 2] << 2)
        return ((self._table[index] >> pattern) & 1).astype(bool)

    def visible_many(self, p0: object, p1: object) -> np.ndarray:
        """bool (N,): whether each segment p0[n]→p1[n] (cell coordinates) touches no blocked cell
        and stays inside the grid."""
        a = as_points(p0, "p0")
        b = as_points(p1, "p1")
        if a.shape != b.shape:
            raise PathError(f"p0 and p1 must have the same shape, got {a.shape} and {b.shape}")
        out = np.empty(len(a), dtype=bool)
        for start in range(0, len(a), _BLOCK_SEGMENTS):
            stop = start + _BLOCK_SEGMENTS
            out[start:stop] = self._visible_block(a[start:stop], b[start:stop])
        return out

    def _visible_block(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Walk all segments together a stretch at a time, dropping each at its first blocked
        cell: most long segments on a cluttered grid are blocked within a few cells, so this
        visits far fewer cells than testing every segment to its end. The stretch doubles each
        round (fewer segments survive), capped so one round stays within ``_CHUNK_POINTS``."""
        delta = b - a
        reach = np.max(np.abs(delta), axis=1)  # cells along the dominant axis
        visible = np.ones(len(a), dtype=bool)
        t_done = np.zeros(len(a))
        pending = np.arange(len(a))
        stretch = _FIRST_STRETCH
        while len(pending):
            step = max(1.0, min(stretch, _CHUNK_POINTS / (3.0 * len(pending)) - 2.0))
            lo = t_done[pending]
            hi = np.minimum(1.0, lo + step / np.maximum(reach[pending], 1e-300))
            last = hi >= 1.0
            d = delta[pending]
            q0 = np.where((lo == 0.0)[:, None], a[pending], a[pending] + lo[:, None] * d)
            q1 = np.where(last[:, None], b[pending], a[pending] + hi[:, None] * d)
            # A split point needs no test of its own (the crossings on either side cover its
            # cell) unless it lies on a plane, which then belongs to neither stretch's crossings.
            on_plane = _base_and_ties(q1)[1].any(axis=1)
            points, seg, _ = _crossings(q0, q1, lo == 0.0, last | on_plane)
            hit = np.bincount(seg, weights=self._blocked_points(points), minlength=len(pending))
            blocked = hit > 0
            visible[pending[blocked]] = False
            t_done[pending] = hi
            pending = pending[~blocked & ~last]
            stretch *= 2.0
        return visible

    def visible(self, p0: object, p1: object) -> bool:
        """Whether the segment p0→p1 (cell coordinates) touches no blocked cell."""
        return bool(self.visible_many(p0, p1)[0])

    def visible_cells(self, cells0: np.ndarray, cells1: np.ndarray) -> np.ndarray:
        """bool (N,): line of sight between the centres of cells0[n] and cells1[n]."""
        return self.visible_many(np.asarray(cells0) + 0.5, np.asarray(cells1) + 0.5)


def line_of_sight(occupancy: np.ndarray, p0: object, p1: object, clearance: float = 0.0) -> bool:
    """Whether the segment p0→p1 (cell coordinates) stays in free cells at least ``clearance``
    from obstacles. For many queries on one grid, build a :class:`LineOfSight` once."""
    return LineOfSight(occupancy, clearance).visible(p0, p1)


def _segment_box_gap(
    a: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray, t: np.ndarray
) -> np.ndarray:
    """Squared distance from a + t·d to the boxes [lo, hi]; t broadcasts as (..., k)."""
    p = a[..., None, :] + t[..., None] * d[..., None, :]
    gap = np.maximum(np.maximum(lo[..., None, :] - p, 0.0), p - hi[..., None, :])
    return np.sum(gap * gap, axis=-1)


def segment_box_distance(
    p0: np.ndarray, p1: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Exact distance between segments p0→p1 and axis-aligned boxes [lo, hi] (all (n, 3), any
    unit); 0 where a segment touches its box.

    Along the segment the squared distance is a convex piecewise quadratic whose pieces end where
    a coordinate crosses a face plane of the box; the minimum is the least of each piece's
    stationary point clipped to the piece, so evaluating those (and the piece ends) is exact.
    """
    a, b = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    d = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = np.concatenate([(lo - a) / d, (hi - a) / d], axis=-1)
    cross = np.where(np.isfinite(cross), np.clip(cross, 0.0, 1.0), 0.0)
    ends = np.sort(np.concatenate([np.zeros((len(a), 1)), cross, np.ones((len(a), 1))], axis=1), 1)
    t0, t1 = ends[:, :-1], ends[:, 1:]
    mid = 0.5 * (t0 + t1)
    p_mid = a[:, None, :] + mid[..., None] * d[:, None, :]
    below, above = p_mid < lo[:, None, :], p_mid > hi[:, None, :]
    # In a piece each axis is below (gap lo − p), inside (0) or above (gap p − hi) its slab:
    # gap = c + t·s with s = ∓d, and the piece's quadratic Σ (c + t s)² is least at −Σcs/Σs².
    c = np.where(
        below, lo[:, None, :] - a[:, None, :], np.where(above, a[:, None, :] - hi[:, None, :], 0.0)
    )
    s = np.where(below, -d[:, None, :], np.where(above, d[:, None, :], 0.0))
    num, den = np.sum(c * s, axis=-1), np.sum(s * s, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        star = np.where(den > 0, -num / den, t0)
    candidates = np.concatenate([ends, np.clip(star, t0, t1)], axis=1)
    return np.sqrt(np.min(_segment_box_gap(a, d, lo, hi, candidates), axis=1))


def segment_clearance_m(
    occupancy: np.ndarray,
    cell_size: object,
    origin: object,
    p0: object,
    p1: object,
    reach_m: float = math.inf,
    boundary_is_obstacle: bool = True,
) -> float:
    """Exact distance (m) from the metric segment p0→p1 to the nearest obstacle cell (a box of
    ``cell_size`` m from ``origin``) and, with ``boundary_is_obstacle``, to the outside of the
    grid (negative when an end lies outside). Only obstacles within ``reach_m`` of the segment's
    bounding box are measured; the answer is then min(distance, reach) for a finite reach."""
    occ = as_occupancy(occupancy)
    cell = np.broadcast_to(np.asarray(cell_size, dtype=float), (3,))
    base = np.broadcast_to(np.asarray(origin, dtype=float), (3,))
    a, b = np.asarray(p0, dtype=float).reshape(3), np.asarray(p1, dtype=float).reshape(3)
    best = math.inf
    if boundary_is_obstacle:
        top = base + np.array(occ.shape) * cell
        ends = np.stack([a, b])
        best = float(np.min(np.minimum(ends - base, top - ends)))
    low, high = np.minimum(a, b), np.maximum(a, b)
    if math.isfinite(reach_m):
        first = np.floor((low - reach_m - base) / cell).astype(np.int64)
        last = np.floor((high + reach_m - base) / cell).astype(np.int64)
        first, last = np.maximum(first, 0), np.minimum(last, np.array(occ.shape) - 1)
        if np.any(last < first):
            return min(best, reach_m)
        window = occ[first[0] : last[0] + 1, first[1] : last[1] + 1, first[2] : last[2] + 1]
        cells = np.argwhere(window) + first
    else:
        cells = np.argwhere(occ)
    if len(cells):
        lo = base + cells * cell
        n = len(cells)
        gap = segment_box_distance(np.tile(a, (n, 1)), np.tile(b, (n, 1)), lo, lo + cell)
        best = min(best, float(np.min(gap)))
    return min(best, reach_m)


def line_of_sight_m(
    occupancy: np.ndarray,
    cell_size: object,
    origin: object,
    p0: object,
    p1: object,
    clearance_m: float,
    boundary_is_obstacle: bool = True,
) -> bool:
    """Whether the metric segment p0→p1 keeps at least ``clearance_m`` metres from every obstacle
    cell (and, with ``boundary_is_obstacle``, from the grid's outside): exact box distances, not
    a cell inflation, so rectangular cells and clearances below a cell are measured as they are."""
    clearance_m = float(clearance_m)
    if not (math.isfinite(clearance_m) and clearance_m >= 0):
        raise ConfigError(f"clearance_m must be a finite number of metres ≥ 0, got {clearance_m!r}")
    reach = clearance_m + 1e-9
    distance = segment_clearance_m(
        occupancy, cell_size, origin, p0, p1, reach, boundary_is_obstacle
    )
    return bool(distance >= clearance_m and (clearance_m > 0 or distance > 0))
