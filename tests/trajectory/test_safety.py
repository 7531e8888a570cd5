"""Safety: clearance queries against brute force, midpoint insertion, uniform slowing."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uavnav.errors import TrajectoryError
from uavnav.maps.grid import GridMap
from uavnav.trajectory.min_snap import MinSnapTrajectory
from uavnav.trajectory.safety import (
    ClearanceMap,
    ensure_clear,
    sample_segments,
    stretch_until_feasible,
)
from uavnav.trajectory.timing import trapezoidal_durations


def brute_force_safe(grid: GridMap, points: np.ndarray, clearance: float) -> np.ndarray:
    """Distance to every obstacle box (and the outside of the grid), one point at a time."""
    origin, cell = np.asarray(grid.origin), np.asarray(grid.cell_size)
    top = origin + np.array(grid.shape) * cell
    boxes = np.argwhere(grid.occupancy)
    out = []
    for p in points:
        if np.any(p < origin) or np.any(p >= top):
            out.append(False)
            continue
        lo = origin + boxes * cell
        gap = np.maximum(np.maximum(lo - p, 0), p - (lo + cell))
        inside = np.any(np.all((lo <= p) & (p < lo + cell), axis=1))
        d_obstacle = np.sqrt((gap**2).sum(axis=1)).min() if len(boxes) else np.inf
        d_outside = np.min(np.concatenate([p - origin, top - p]))
        out.append(not inside and min(d_obstacle, d_outside) >= clearance)
    return np.array(out)


def test_clearance_hand_worked_with_rectangular_cells():
    occ = np.zeros((5, 5, 5), bool)
    occ[2, 2, 2] = True  # box x∈[1, 1.5), y∈[4, 6), z∈[2, 3) with cells 0.5 × 2 × 1
    grid = GridMap(occ, (0, 0, 0), (4, 4, 4), cell_size=(0.5, 2.0, 1.0))
    field = ClearanceMap(grid, 0.3)
    pts = np.array(
        [
            [1.75, 5.0, 2.5],  # 0.25 m beyond the +x face: too close
            [1.85, 5.0, 2.5],  # 0.35 m: clear
            [1.25, 3.75, 2.5],  # 0.25 m below the −y face
            [1.25, 5.0, 3.35],  # 0.35 m above the top
            [1.25, 5.0, 2.5],  # inside the obstacle
            [1.25, 5.0, -0.1],  # outside the grid
            [1.25, 5.0, 0.2],  # 0.2 m above the ground (outside counts as obstacle)
        ]
    )
    np.testing.assert_array_equal(
        field.is_safe(pts), [False, True, False, True, False, False, False]
    )
    loose = ClearanceMap(grid, 0.3, boundary_is_obstacle=False)
    assert loose.is_safe(pts[6:])[0]


def test_clearance_matches_brute_force():
    rng = np.random.default_rng(0)
    occ = rng.random((6, 7, 4)) < 0.2
    occ[0, 0, 0] = occ[5, 6, 3] = False
    grid = GridMap(occ, (0, 0, 0), (5, 6, 3), cell_size=(0.7, 1.0, 0.5), origin=(1.0, -2.0, 0.0))
    points = (
        grid.origin
        + rng.uniform(-0.2, 1.05, size=(3000, 3)) * np.array(grid.shape) * grid.cell_size
    )
    for clearance in (0.0, 0.25, 0.9):
        np.testing.assert_array_equal(
            ClearanceMap(grid, clearance).is_safe(points), brute_force_safe(grid, points, clearance)
        )


def test_samples_are_closer_than_the_spacing():
    w = np.array([[0, 0, 0], [5, 0, 0], [5, 5, 2]], dtype=float)
    traj = MinSnapTrajectory.through(w, [1.0, 3.0])
    points, owner = sample_segments(traj.position, 0.05)
    assert np.linalg.norm(np.diff(points[owner == 0], axis=0), axis=1).max() <= 0.05
    assert np.linalg.norm(np.diff(points[owner == 1], axis=0), axis=1).max() <= 0.05
    np.testing.assert_allclose(points[0], w[0]) and np.testing.assert_allclose(points[-1], w[-1])


def corridor() -> GridMap:
    """An L-shaped corridor one cell wide: row 1 for cols 1..8, then col 8 for rows 1..8."""
    occ = np.ones((10, 10, 3), bool)
    occ[1, 1:9, 1] = False
    occ[1:9, 8, 1] = False
    return GridMap(occ, (1, 1, 1), (8, 8, 1))


def build(w: np.ndarray) -> MinSnapTrajectory:
    return MinSnapTrajectory.through(w, trapezoidal_durations(w, 2.0, 2.0))


def test_midpoints_are_inserted_until_the_corner_is_clear():
    grid = corridor()
    w = grid.to_metric(np.array([[1, 1, 1], [1, 8, 1], [8, 8, 1]]))
    first = build(w)
    points, _ = sample_segments(first.position, 0.05)
    assert not brute_force_safe(grid, points, 0.3).all()  # the plain spline cuts the corner
    result = ensure_clear(build, w, grid, clearance_m=0.3)
    assert result.insertions >= 1
    assert len(result.waypoints) == 3 + result.insertions
    np.testing.assert_allclose(result.waypoints[0], w[0]) and np.testing.assert_allclose(
        result.waypoints[-1], w[-1]
    )
    # Midpoints of chord points stay on the chords: every waypoint lies on the original polyline.
    for p in result.waypoints:
        on_chord = [
            np.linalg.norm(np.cross(p - a, b - a)) < 1e-9
            and -1e-9 <= (p - a) @ (b - a) <= (b - a) @ (b - a) + 1e-9
            for a, b in itertools.pairwise(w)
        ]
        assert any(on_chord), p
    points, _ = sample_segments(result.trajectory.position, 0.02)
    assert brute_force_safe(grid, points, 0.3).all()


def test_ensure_clear_errors_name_the_segment():
    grid = corridor()
    w = grid.to_metric(np.array([[1, 1, 1], [1, 8, 1], [8, 8, 1]]))
    with pytest.raises(TrajectoryError, match=r"after 0 midpoint insertions .* segment \d"):
        ensure_clear(build, w, grid, clearance_m=0.3, max_insertions=0)
    cut = grid.to_metric(np.array([[1, 1, 1], [8, 8, 1]]))  # the chord crosses the wall
    with pytest.raises(TrajectoryError, match="segment 0's straight line"):
        ensure_clear(build, cut, grid, clearance_m=0.3)
    with pytest.raises(TrajectoryError, match="waypoint 1"):
        ensure_clear(build, np.array([w[0], [0.5, 0.5, 0.5]]), grid, clearance_m=0.3)
    with pytest.raises(TrajectoryError, match="clearance_m"):
        ensure_clear(build, w, grid, clearance_m=-1.0)


def test_stretch_finds_the_analytic_factor():
    # Acceleration scales as 1/k² when time stretches by k: the limit a_lim needs k = √(a/a_lim).
    w = np.array([[0, 0, 1], [3, 0, 1], [3, 3, 2]], dtype=float)
    traj = build(w)
    t = np.linspace(0, traj.duration, 4001)
    peak = np.linalg.norm(traj.flat(t).acceleration, axis=-1).max()
    limit = peak / 3.0

    def check(candidate: MinSnapTrajectory) -> str | None:
        ts = np.linspace(0, candidate.duration, 4001)
        acc = np.linalg.norm(candidate.flat(ts).acceleration, axis=-1).max()
        return None if acc <= limit else "thrust"

    result = stretch_until_feasible(traj.time_scaled, check, rtol=1e-3)
    assert result.factor == pytest.approx(np.sqrt(3.0), rel=2e-3)
    assert result.factor >= np.sqrt(3.0) * (1 - 1e-9)
    assert result.active_bound == "thrust"
    assert check(result.trajectory) is None
    same = stretch_until_feasible(traj.time_scaled, lambda c: None)
    assert same.factor == 1.0 and same.active_bound is None
    with pytest.raises(TrajectoryError, match="'tilt' limit"):
        stretch_until_feasible(traj.time_scaled, lambda c: "tilt", max_factor=3.0)
