"""Make a smooth trajectory safe: keep it clear of obstacles, then slow it until it is flyable.

A minimum-snap spline cuts corners and overshoots between waypoints, so a path that is clear as
straight lines may not be clear as a spline. :func:`ensure_clear` bounds the spline's distance
from the obstacle boxes (metres) between dense samples and, where a segment comes closer than
the clearance, adds that segment's straight-line midpoint as a waypoint and solves again; for a
line-of-sight-pruned path the midpoint is free, and each insertion pulls the spline toward the
chord.
:func:`stretch_until_feasible` slows the whole trajectory uniformly until a feasibility check
(thrust, tilt, body rates — the flight model's business, passed in as a callback) passes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, NamedTuple, Protocol, TypeVar

import numpy as np

from uavnav.errors import TrajectoryError
from uavnav.maps.grid import GridMap
from uavnav.maps.obstacle_distance import ObstacleDistance
from uavnav.trajectory.inputs import as_waypoints
from uavnav.trajectory.polynomial import PiecewisePolynomial


class WaypointTrajectory(Protocol):
    """A solved trajectory that knows its waypoints: segment i joins waypoints i and i+1."""

    @property
    def position(self) -> PiecewisePolynomial: ...

    @property
    def waypoints(self) -> np.ndarray: ...


Traj = TypeVar("Traj", bound=WaypointTrajectory)
Ref = TypeVar("Ref")


class ClearanceMap:
    """Distance queries against a grid's obstacles: is a metric point at least ``clearance`` away?

    Obstacles are the occupied cells as boxes (rectangular cells allowed), measured exactly by
    :class:`~uavnav.maps.obstacle_distance.ObstacleDistance`; with ``boundary_is_obstacle`` the
    outside of the grid counts as obstacle too (the ground, the walls of the mapped volume), and
    a point outside the grid is always unsafe.
    """

    def __init__(
        self, grid: GridMap, clearance_m: float, boundary_is_obstacle: bool = True
    ) -> None:
        clearance_m = float(clearance_m)
        if not (math.isfinite(clearance_m) and clearance_m >= 0):
            raise TrajectoryError(f"clearance_m must be non-negative and finite, got {clearance_m}")
        self.grid = grid
        self.clearance = clearance_m
        self.boundary_is_obstacle = boundary_is_obstacle
        self._distance = ObstacleDistance.of(grid)

    def distance(self, points: np.ndarray, upto: float = math.inf) -> np.ndarray:
        """(n,) metres from each point to the nearest obstacle box (and, with
        ``boundary_is_obstacle``, the grid's outside, negative beyond it), capped at ``upto``."""
        if self.boundary_is_obstacle:
            return self._distance.clearance(points, upto)
        return self._distance.to_obstacles(points, upto)

    def is_safe(self, points: np.ndarray) -> np.ndarray:
        """(n,) bool: inside the grid and farther than the clearance from every obstacle."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        safe = self.grid.is_free(self.grid.to_cell(points))
        if self.clearance > 0 and safe.any():
            safe[safe] = self.distance(points[safe], upto=self.clearance) >= self.clearance
        return safe


def box_distance(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Euclidean distance from points (..., 3) to the axis-aligned boxes [lo, hi] (..., 3)
    broadcast against them; 0 inside a box."""
    gap = np.maximum(np.maximum(lo - points, 0.0), points - hi)
    return np.sqrt(np.sum(gap * gap, axis=-1))


def obstacle_distance(grid: GridMap, points: np.ndarray) -> np.ndarray:
    """(n,) exact distance (m) from each metric point to the nearest obstacle cell, each cell a
    box of ``grid.cell_size`` from ``grid.origin``; 0 inside an obstacle, inf on a map without
    any. The map's boundary is not an obstacle here (see
    :class:`~uavnav.maps.obstacle_distance.ObstacleDistance` for how it stays exact)."""
    return ObstacleDistance.of(grid).to_obstacles(points)


def speed_bounds(position: PiecewisePolynomial) -> np.ndarray:
    """(S,) an upper bound of the speed on each segment: the largest norm of the Bernstein
    coefficients of its velocity (the velocity curve lies in their convex hull)."""
    c = np.asarray(position.coefficients)  # (S, D+1, dim), ascending powers of local time
    degree = c.shape[1] - 1
    if degree < 1:
        return np.zeros(position.n_segments)
    n = degree - 1
    m = np.arange(n + 1)
    powers = position.durations[:, None] ** m[None, :]
    a = (m + 1)[None, :, None] * c[:, 1:, :] * powers[:, :, None]  # velocity in s = τ/T
    to_bernstein = np.array(
        [[math.comb(k, j) / math.comb(n, j) if j <= k else 0.0 for j in m] for k in m]
    )
    b = np.einsum("kj,sjd->skd", to_bernstein, a)
    return np.max(np.linalg.norm(b, axis=-1), axis=1) / position.durations


class ClearanceSamples(NamedTuple):
    """Samples of a trajectory that bound its distance from obstacles between them."""

    points: np.ndarray
    """(n, 3) positions, every segment's ends included."""
    owner: np.ndarray
    """(n,) the segment each sample lies on."""
    step: np.ndarray
    """(n,) for sample k and k+1 on one segment, a bound of the path length between them (the
    segment's speed bound × the time step); 0 for the last sample of a segment."""


def clearance_samples(position: PiecewisePolynomial, spacing: float) -> ClearanceSamples:
    """Samples at most ``spacing`` metres of path apart, by each segment's speed bound
    (:func:`speed_bounds`): a vehicle on the spline between two samples ``d_k`` and ``d_k+1``
    from the nearest obstacle is never nearer than ``(d_k + d_k+1 − step_k) / 2``."""
    bounds = speed_bounds(position)
    points, owners, steps = [], [], []
    for i in range(position.n_segments):
        t0, t1 = position.breakpoints[i], position.breakpoints[i + 1]
        n = max(1, math.ceil(bounds[i] * (t1 - t0) / spacing))
        points.append(position.evaluate(np.linspace(t0, t1, n + 1)))
        owners.append(np.full(n + 1, i))
        step = np.full(n + 1, bounds[i] * (t1 - t0) / n)
        step[-1] = 0.0
        steps.append(step)
    return ClearanceSamples(np.concatenate(points), np.concatenate(owners), np.concatenate(steps))


def interval_clearance(samples: ClearanceSamples, distance: np.ndarray) -> np.ndarray:
    """(n,) a lower bound of the distance from obstacles on the spline from sample k to k+1
    (the last sample of a segment: its own distance), given each sample's ``distance``."""
    nxt = np.append(distance[1:], distance[-1])
    return np.where(samples.step > 0, 0.5 * (distance + nxt - samples.step), distance)


def sample_segments(
    position: PiecewisePolynomial, spacing: float, min_samples: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """Points along every segment no farther than ``spacing`` apart, and their segment index."""
    points, owners = [], []
    for i in range(position.n_segments):
        t0, t1 = position.breakpoints[i], position.breakpoints[i + 1]
        n = min_samples
        while True:
            pts = position.evaluate(np.linspace(t0, t1, n + 1))
            step = float(np.max(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
            if step <= spacing or n >= 1 << 20:
                break
            n = max(2 * n, math.ceil(n * step / spacing) + 1)
        points.append(pts)
        owners.append(np.full(pts.shape[0], i))
    return np.concatenate(points), np.concatenate(owners)


@dataclass(frozen=True)
class ClearResult(Generic[Traj]):
    """What :func:`ensure_clear` returns."""

    trajectory: Traj
    """The clear trajectory."""
    waypoints: np.ndarray
    """Its waypoints, inserted midpoints included."""
    insertions: int
    """Midpoints added."""


def ensure_clear(
    build: Callable[[np.ndarray], Traj],
    waypoints: np.ndarray,
    grid: GridMap,
    clearance_m: float,
    max_insertions: int = 32,
    spacing_fraction: float = 0.02,
    boundary_is_obstacle: bool = True,
) -> ClearResult[Traj]:
    """Solve ``build(waypoints)`` and insert segment midpoints until the trajectory is clear.

    ``build`` maps (N, 3) metric waypoints to a solved trajectory (it picks the durations, e.g.
    from :func:`~uavnav.trajectory.timing.trapezoidal_durations`). The check is of the whole
    curve, not only of samples: samples are at most ``spacing_fraction`` × the clearance (× the
    smallest cell edge for a clearance of 0) of path apart (:func:`clearance_samples`), and an
    interval passes only when its lower bound (:func:`interval_clearance`) is at least the
    clearance; the bound gives away at most half the spacing. Raises :class:`TrajectoryError`
    naming the segment and the point when a midpoint to insert is itself unsafe (the straight
    line is not clear) or when ``max_insertions`` midpoints did not clear it.
    """
    if not (0 < spacing_fraction <= 1):
        raise TrajectoryError(f"spacing_fraction must be in (0, 1], got {spacing_fraction}")
    if int(max_insertions) != max_insertions or max_insertions < 0:
        raise TrajectoryError(
            f"max_insertions must be a non-negative integer, got {max_insertions}"
        )
    w = as_waypoints(waypoints)
    if w.shape[1] != 3:
        raise TrajectoryError(f"waypoints must be (N, 3) metres, got shape {w.shape}")
    field = ClearanceMap(grid, clearance_m, boundary_is_obstacle)
    unsafe_waypoints = np.flatnonzero(~field.is_safe(w))
    if unsafe_waypoints.size:
        i = int(unsafe_waypoints[0])
        raise TrajectoryError(
            f"waypoint {i} {w[i].tolist()} (cell {grid.to_cell(w[i]).tolist()}) is within "
            f"{clearance_m} m of an obstacle or outside the grid"
        )
    spacing = spacing_fraction * (field.clearance or min(grid.cell_size))
    inserted = 0
    while True:
        traj = build(w)
        used = np.asarray(traj.waypoints, dtype=float)
        samples = clearance_samples(traj.position, spacing)
        distance = field.distance(samples.points, upto=field.clearance + spacing)
        low = interval_clearance(samples, distance)
        bad = (low < field.clearance) | (low <= 0)
        if not bad.any():
            return ClearResult(trajectory=traj, waypoints=used, insertions=inserted)
        owner = samples.owner
        segments = np.unique(owner[bad])
        first = int(np.flatnonzero(bad)[0])
        where = (
            f"segment {int(owner[first])} (waypoints {used[owner[first]].tolist()} → "
            f"{used[owner[first] + 1].tolist()}) comes within {max(float(low[first]), 0.0):.4f} m "
            f"of an obstacle or the map's edge near {samples.points[first].tolist()}"
        )
        if inserted + segments.size > max_insertions:
            raise TrajectoryError(
                f"trajectory still not clear by {clearance_m} m after {inserted} midpoint "
                f"insertions (limit {max_insertions}): {where}"
            )
        mids = 0.5 * (used[segments] + used[segments + 1])
        mid_bad = np.flatnonzero(~field.is_safe(mids))
        if mid_bad.size:
            s = int(segments[mid_bad[0]])
            raise TrajectoryError(
                f"segment {s}'s straight line from {used[s].tolist()} to {used[s + 1].tolist()} "
                f"is not clear by {clearance_m} m at its midpoint {mids[mid_bad[0]].tolist()}; "
                "its waypoints do not have line of sight with that clearance"
            )
        w = np.insert(used, segments + 1, mids, axis=0)
        inserted += int(segments.size)


@dataclass(frozen=True)
class StretchResult(Generic[Ref]):
    """What :func:`stretch_until_feasible` returns."""

    trajectory: Ref
    """The feasible trajectory (durations × factor)."""
    factor: float
    """Time scale applied, ≥ 1 (1 when already feasible)."""
    active_bound: str | None
    """The bound the check named at the largest infeasible factor tried; None if never violated."""


def stretch_until_feasible(
    build: Callable[[float], Ref],
    check: Callable[[Ref], str | None],
    growth: float = 1.25,
    max_factor: float = 20.0,
    rtol: float = 0.01,
) -> StretchResult[Ref]:
    """Smallest time scale (within ``rtol``) at which ``check(build(factor))`` passes.

    ``build(factor)`` returns the trajectory with every duration multiplied by ``factor`` (e.g.
    ``traj.time_scaled``); ``check`` returns None when it is flyable, else the name of the bound
    it breaks (``"thrust"``, ``"tilt"``, ``"body_rate"``, …). Factors grow geometrically by
    ``growth`` until the check passes, then bisection narrows the bracket to ``rtol``.
    """
    if not (growth > 1 and math.isfinite(growth)):
        raise TrajectoryError(f"growth must be a finite factor > 1, got {growth}")
    if not (max_factor >= 1 and math.isfinite(max_factor)):
        raise TrajectoryError(f"max_factor must be ≥ 1 and finite, got {max_factor}")
    if not (0 < rtol < 1):
        raise TrajectoryError(f"rtol must be in (0, 1), got {rtol}")
    traj = build(1.0)
    violated = check(traj)
    if violated is None:
        return StretchResult(trajectory=traj, factor=1.0, active_bound=None)
    low, active = 1.0, violated
    high = 1.0
    while True:
        high = min(high * growth, max_factor)
        candidate = build(high)
        violated = check(candidate)
        if violated is None:
            break
        low, active = high, violated
        if high >= max_factor:
            raise TrajectoryError(
                f"trajectory still breaks the {violated!r} limit when slowed {max_factor}× "
                "(max_factor); the limits cannot be met by slowing down"
            )
    good = candidate
    while high - low > rtol * high:
        mid = 0.5 * (low + high)
        candidate = build(mid)
        violated = check(candidate)
        if violated is None:
            high, good = mid, candidate
        else:
            low, active = mid, violated
    return StretchResult(trajectory=good, factor=high, active_bound=active)
