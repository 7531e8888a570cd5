"""From a grid path to waypoints whose straight segments keep a metric clearance, at any cell size.

On a fine grid a planned or learned path runs next to walls: its cell centres are half a cell
from an obstacle's face, far inside any useful clearance. :func:`clear_waypoints` therefore
first moves the path off the walls: every stretch of cells whose centres come closer than the
clearance to an obstacle box (or the map's edge) is replaced by the fewest-moves detour through
cells that keep it, searched only in a tube around that stretch, so the path keeps its route and
is not sent around another way. Where the tube holds no such detour (a passage narrower than
twice the clearance) the flight is refused, naming the path cells and the largest clearance the
free space along them allows, before any trajectory is solved. The clear path is then pruned to
few waypoints (the exact fewest-segment pruning of :mod:`uavnav.plan.waypoints`, over pairs at
most :data:`PRUNE_BAND` cells apart so that paths of thousands of cells stay fast) and each
segment is checked by exact segment-to-box distances; a segment that misses the clearance is
replaced by a greedy chain of clear segments over the cells between its ends.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy import ndimage

from uavnav.errors import ConfigError, PathError
from uavnav.maps.grid import GridMap
from uavnav.maps.obstacle_distance import ObstacleDistance
from uavnav.plan.astar import grid_path
from uavnav.plan.line_of_sight import (
    LineOfSight,
    line_of_sight_m,
    segment_clearance_m,
    traversed_cells,
)
from uavnav.plan.waypoints import as_cells
from uavnav.trajectory.safety import ClearanceMap

#: Pruning tests line of sight between path cells at most this many cells apart along the path:
#: below it the pruning is the exact fewest-segment one, above it the cost grows linearly.
PRUNE_BAND = 256


def _cell(cell: np.ndarray) -> tuple[int, ...]:
    return tuple(int(v) for v in cell)


def segment_clear(grid: GridMap, a: np.ndarray, b: np.ndarray, clearance_m: float) -> bool:
    """The straight segment a→b (m) keeps ``clearance_m`` from obstacles and the map's outside:
    exact box distances (the metric line-of-sight test), not samples along it."""
    return line_of_sight_m(grid.occupancy, grid.cell_size, grid.origin, a, b, clearance_m)


def dense_path(grid: GridMap, path: np.ndarray) -> np.ndarray:
    """The path with every jump between non-adjacent cells (any-angle vertices) filled by the
    cells its segment traverses; refuses a path through obstacles or off the grid."""
    free = grid.is_free(path)
    if not free.all():
        bad = int(np.argmin(free))
        raise PathError(
            f"path cell {bad} {_cell(path[bad])} is outside the grid {grid.shape} or an obstacle"
        )
    out = [path[:1]]
    for a, b in itertools.pairwise(path):
        if np.max(np.abs(b - a)) <= 1:
            out.append(b[None])
            continue
        between = traversed_cells(a + 0.5, b + 0.5)
        if not grid.is_free(between).all():
            raise PathError(
                f"path step {_cell(a)} → {_cell(b)} passes through an obstacle (no line of sight)"
            )
        out.append(between[1:])
    return np.concatenate(out)


def _refuse(
    grid: GridMap, path: np.ndarray, first: int, last: int, clearance_m: float, best: float
) -> ConfigError:
    middle = np.round(grid.to_metric(path[(first + last) // 2]), 3).tolist()
    return ConfigError(
        f"flight.clearance {clearance_m} m cannot be kept along the path at cells {first}–{last} "
        f"({_cell(path[first])} … {_cell(path[last])}, middle {middle} m, on map {grid.name!r}): "
        f"the free space there keeps at most {best:.3f} m from obstacles and the map's edge; "
        f"lower flight.clearance to {math.floor(best * 1000) / 1000} m or less, or fly a path "
        "with more room"
    )


def _window_clearance(
    grid: GridMap,
    lo: np.ndarray,
    hi: np.ndarray,
    wanted: np.ndarray,
    field: ClearanceMap,
    exact: bool = False,
) -> np.ndarray:
    """Clearance (m, capped at the field's clearance; 0 for obstacles) of the centres of the
    cells ``lo..hi`` where ``wanted``. A distance transform of the window grown by clearance +
    a cell diagonal gives each centre's lattice distance to the nearest obstacle centre, which
    is at least its box distance and at most half a diagonal more: only the cells where that
    leaves the answer open are measured exactly (all of them with ``exact``)."""
    clearance = field.clearance
    cell = np.asarray(grid.cell_size)
    diagonal = float(np.linalg.norm(cell))
    grow = np.ceil((clearance + diagonal) / cell).astype(np.int64)
    outer_lo = np.maximum(lo - grow, 0)
    outer_hi = np.minimum(hi + grow, np.array(grid.shape) - 1)
    outer = grid.occupancy[tuple(slice(a, b + 1) for a, b in zip(outer_lo, outer_hi, strict=True))]
    inner = tuple(slice(a, b + 1) for a, b in zip(lo - outer_lo, hi - outer_lo, strict=True))
    if outer.any():
        lattice = ndimage.distance_transform_edt(~outer, sampling=cell)[inner]
    else:
        lattice = np.full(outer[inner].shape, np.inf)
    cells = np.stack(
        np.meshgrid(*[np.arange(a, b + 1) for a, b in zip(lo, hi, strict=True)], indexing="ij"),
        axis=-1,
    )
    edge = ObstacleDistance.of(grid).to_boundary(grid.to_metric(cells.reshape(-1, 3)))
    edge = edge.reshape(lattice.shape)
    estimate = np.minimum(lattice, edge)
    distance = np.where(np.minimum(lattice - 0.5 * diagonal, edge) >= clearance, clearance, 0.0)
    unsure = wanted & ((estimate >= clearance) & (distance < clearance) | exact)
    distance[unsure] = field.distance(grid.to_metric(cells[unsure]), upto=clearance)
    distance[outer[inner]] = 0.0
    return np.where(wanted, distance, 0.0)


def _detour(
    grid: GridMap,
    path: np.ndarray,
    i: int,
    j: int,
    field: ClearanceMap,
) -> np.ndarray:
    """Cells from path[i] to path[j] (both clear) through cells that keep the clearance, in a
    tube of radius clearance + 2 cell edges around path[i..j]; a :class:`ConfigError` naming
    the stretch and what the map allows there when the tube holds none."""
    clearance = field.clearance
    cell = np.asarray(grid.cell_size)
    radius = clearance + 2.0 * float(cell.max())
    pad = np.ceil(radius / cell).astype(np.int64)
    stretch = path[i : j + 1]
    lo = np.maximum(stretch.min(axis=0) - pad, 0)
    hi = np.minimum(stretch.max(axis=0) + pad, np.array(grid.shape) - 1)
    shape = tuple(int(v) for v in hi - lo + 1)
    on_path = np.ones(shape, dtype=bool)
    on_path[tuple((stretch - lo).T)] = False
    tube = ndimage.distance_transform_edt(on_path, sampling=cell) <= radius
    distance = _window_clearance(grid, lo, hi, tube, field)
    start, goal = tuple(path[i] - lo), tuple(path[j] - lo)
    passable = tube & (distance >= clearance)
    structure = ndimage.generate_binary_structure(3, 1)
    labels, _ = ndimage.label(passable, structure)
    if labels[start] != labels[goal]:
        # The widest route in the tube: bisect over the clearances its cells have.
        distance = _window_clearance(grid, lo, hi, tube, field, exact=True)
        levels = np.unique(distance[tube & (distance < clearance)])
        low, high = 0, len(levels)  # levels[:low] connect the ends, levels[high:] do not
        while low < high:
            mid = (low + high) // 2
            labels, _ = ndimage.label(tube & (distance >= levels[mid]), structure)
            if labels[start] == labels[goal]:
                low = mid + 1
            else:
                high = mid
        best = float(levels[low - 1]) if low else 0.0
        raise _refuse(grid, path, i + 1, j - 1, clearance, best)
    window = GridMap(~passable, start, goal, name=grid.name)
    return grid_path(window, LineOfSight(window.occupancy)) + lo


def clear_path(grid: GridMap, path: np.ndarray, clearance_m: float) -> np.ndarray:
    """The dense path with every stretch of cells nearer than ``clearance_m`` to an obstacle box
    or the map's edge replaced by a detour that keeps it (see the module docstring)."""
    field = ClearanceMap(grid, clearance_m)
    path = dense_path(grid, path)
    distance = field.distance(grid.to_metric(path), upto=clearance_m)
    clear = distance >= clearance_m
    for end, k in (("start", 0), ("goal", len(path) - 1)):
        if not clear[k]:
            raise ConfigError(
                f"flight.clearance {clearance_m} m cannot be kept at the path's {end} "
                f"{_cell(path[k])} on map {grid.name!r}: its centre is {distance[k]:.3f} m from "
                "an obstacle or the map's edge; lower flight.clearance or move the "
                f"{end}"
            )
    if clear.all():
        return path
    out = [path[:1]]
    k = 0
    while k < len(path) - 1:
        if clear[k + 1]:
            out.append(path[k + 1 : k + 2])
            k += 1
            continue
        j = k + 1 + int(np.argmax(clear[k + 1 :]))  # the next clear cell
        out.append(_detour(grid, path, k, j, field)[1:])
        k = j
    return np.concatenate(out)


def near_walls(grid: GridMap, clearance_m: float) -> np.ndarray:
    """bool (R, C, A): obstacles and the cells whose centres lie roughly within ``clearance_m``
    of one or of the map's edge (lattice distance to the nearest obstacle centre less half the
    largest cell edge: one distance transform, not exact). Pruning's line of sight avoids them,
    so few pruned segments need repair; the exact check comes after."""
    cell = np.asarray(grid.cell_size)
    occ = grid.occupancy
    near = occ.copy()
    if clearance_m > 0 and occ.any():
        near |= ndimage.distance_transform_edt(~occ, sampling=cell) - 0.5 * cell.max() < clearance_m
    for axis, n in enumerate(grid.shape):
        centres = (np.arange(n) + 0.5) * cell[axis]
        edge = np.minimum(centres, n * cell[axis] - centres) < clearance_m
        shape = [1, 1, 1]
        shape[axis] = n
        near |= edge.reshape(shape)
    return near


def _fewest_segments(grid: GridMap, path: np.ndarray, band: int, clearance_m: float) -> np.ndarray:
    """Indices of the fewest-segment (then shortest) subsequence of ``path`` whose segments
    have grid line of sight past :func:`near_walls` (the path's own cells always pass), over
    pairs at most ``band`` apart: for a path within the band on a map whose free cells are all
    clear, what :func:`~uavnav.plan.waypoints.prune_waypoints` keeps."""
    k = len(path)
    if k == 1:
        return np.zeros(1, dtype=np.int64)
    blocked = near_walls(grid, clearance_m)
    blocked[tuple(path.T)] = False
    los = LineOfSight(blocked)
    i, gap = np.divmod(np.arange(k * band), band)
    j = i + gap + 1
    keep = j < k
    i, j = i[keep], j[keep]
    seen = np.zeros((k, band), dtype=bool)  # seen[j, g]: cell j − 1 − g sees cell j
    seen[j, j - i - 1] = los.visible_cells(path[i], path[j])
    hops = np.full(k, np.iinfo(np.int64).max, dtype=np.int64)
    length = np.full(k, np.inf)
    parent = np.full(k, -1, dtype=np.int64)
    hops[0], length[0] = 0, 0.0
    for b in range(1, k):
        first = max(0, b - band)
        src = first + np.flatnonzero(seen[b, : b - first][::-1] & np.isfinite(length[first:b]))
        if len(src) == 0:
            continue
        cand = length[src] + np.linalg.norm(path[src] - path[b], axis=1)
        cand = np.where(hops[src] == hops[src].min(), cand, np.inf)
        best = src[int(np.argmin(cand))]
        parent[b], hops[b] = best, hops[best] + 1
        length[b] = length[best] + float(np.linalg.norm(path[best] - path[b]))
    if not np.isfinite(length[-1]):
        blind = int(np.flatnonzero(~seen[1:, 0])[0])
        raise PathError(
            f"path cells {blind} {_cell(path[blind])} and {blind + 1} {_cell(path[blind + 1])} "
            "have no line of sight"
        )
    order = [k - 1]
    while order[-1] != 0:
        order.append(int(parent[order[-1]]))
    return np.array(order[::-1], dtype=np.int64)


def clear_waypoints(
    grid: GridMap, path: object, clearance_m: float, band: int = PRUNE_BAND
) -> np.ndarray:
    """Waypoint cells (M, 3) from the grid path's start to its goal whose straight segments keep
    ``clearance_m`` metres from every obstacle box and the map's edge (see the module
    docstring); a :class:`ConfigError` naming where when the map cannot give that clearance."""
    cells = clear_path(grid, as_cells(path, "grid path"), clearance_m)
    index = _fewest_segments(grid, cells, band, clearance_m)
    out = [cells[0]]
    for i, j in itertools.pairwise(index):
        if segment_clear(grid, grid.to_metric(cells[i]), grid.to_metric(cells[j]), clearance_m):
            out.append(cells[j])
            continue
        start = i
        while start < j:  # greedy: the farthest cell the current one sees with the clearance
            a = grid.to_metric(cells[start])
            for cand in range(j, start, -1):
                if segment_clear(grid, a, grid.to_metric(cells[cand]), clearance_m):
                    break
            else:  # two clear neighbours whose step dips nearer (a box's edge beside it)
                best = segment_clearance_m(
                    grid.occupancy, grid.cell_size, grid.origin, a, grid.to_metric(cells[start + 1])
                )
                raise _refuse(grid, cells, start, start + 1, clearance_m, best)
            out.append(cells[cand])
            start = cand
    return np.array(out, dtype=np.int64)
