"""Minimum-derivative splines: analytic pieces, optimality, continuity, a dense QP reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavnav.errors import TrajectoryError
from uavnav.trajectory.flat import Reference
from uavnav.trajectory.inputs import merge_close_waypoints
from uavnav.trajectory.min_derivative import minimum_derivative, minimum_snap, pieces_from_knots
from uavnav.trajectory.min_snap import MinSnapTrajectory

#: Rest-to-rest single pieces q(s) = p0 + (p1 − p0)·h(s), s = τ/T, for each order r.
REST_TO_REST = {
    2: lambda s: 3 * s**2 - 2 * s**3,
    3: lambda s: 10 * s**3 - 15 * s**4 + 6 * s**5,
    4: lambda s: 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7,
    5: lambda s: 126 * s**5 - 420 * s**6 + 540 * s**7 - 315 * s**8 + 70 * s**9,
}


def random_problem(seed: int, n: int = 7, dim: int = 3):
    rng = np.random.default_rng(seed)
    return rng.normal(scale=4.0, size=(n, dim)), rng.uniform(0.2, 5.0, n - 1)


@pytest.mark.parametrize("r", [2, 3, 4, 5])
def test_single_segment_is_the_analytic_rest_to_rest_piece(r):
    p0, p1, T = np.array([1.0, -2.0, 0.5]), np.array([4.0, 1.0, 3.0]), 2.5
    poly = minimum_derivative(np.stack([p0, p1]), [T], order=r)
    assert poly.degree == 2 * r - 1
    s = np.linspace(0, 1, 11)
    expected = p0 + (p1 - p0) * REST_TO_REST[r](s)[:, None]
    np.testing.assert_allclose(poly.evaluate(s * T), expected, atol=1e-12)


def test_minimum_snap_is_the_degree_seven_snap_optimum():
    """Checked against references of its own, not against minimum_derivative: the analytic
    rest-to-rest piece 35s⁴ − 84s⁵ + 70s⁶ − 20s⁷ on one segment, the dense KKT solve of the
    snap QP on several."""
    one = minimum_snap(np.array([[0.0], [3.0]]), [2.0])
    assert one.degree == 7
    s = np.linspace(0, 1, 9)
    np.testing.assert_allclose(one.evaluate(2.0 * s)[:, 0], 3.0 * REST_TO_REST[4](s), atol=1e-12)
    rng = np.random.default_rng(3)
    w, d = rng.normal(size=(5, 1)) * 2, rng.uniform(0.7, 1.5, 4)
    reference = dense_qp(w[:, 0], d, 4)
    np.testing.assert_allclose(minimum_snap(w, d).coefficients[:, :, 0], reference, atol=1e-8)


@pytest.mark.parametrize("r", [2, 3, 4, 5])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_passes_through_waypoints_and_is_smooth_to_derivative_2r_minus_2(r, seed):
    w, d = random_problem(seed, n=9)
    poly = minimum_derivative(w, d, order=r)
    scale = np.abs(w).max()
    np.testing.assert_allclose(poly.evaluate(poly.breakpoints), w, atol=1e-11 * scale)
    start, end = poly.knot_values(0)
    np.testing.assert_allclose(end, w[1:], atol=1e-11 * scale)
    for k in range(1, 2 * r - 1):
        start, end = poly.knot_values(k)
        size = max(np.abs(start).max(), np.abs(end).max())
        assert np.abs(end[:-1] - start[1:]).max() <= 1e-9 * size, f"derivative {k} jumps"
    for k in range(1, r):  # rest at both ends
        start, end = poly.knot_values(k)
        assert np.abs(start[0]).max() < 1e-9 * scale and np.abs(end[-1]).max() < 1e-9 * scale
    # Degree 2r-1 pieces: derivative 2r-1 does jump (the spline is not one polynomial).
    start, end = poly.knot_values(2 * r - 1)
    assert np.abs(end[:-1] - start[1:]).max() > 1e-6 * np.abs(start).max()


def dense_qp(w: np.ndarray, d: np.ndarray, r: int) -> np.ndarray:
    """Reference: the KKT system of the QP in physical-time monomials, one axis, dense.

    Only continuity up to derivative r−1 is imposed; the optimum must supply the rest.
    """
    n_seg, n_c = len(d), 2 * r
    q = np.zeros((n_seg * n_c, n_seg * n_c))
    rows, rhs = [], []

    def deriv_row(seg, tau, k):
        row = np.zeros(n_seg * n_c)
        for j in range(k, n_c):
            row[seg * n_c + j] = math.perm(j, k) * tau ** (j - k)
        return row

    for i, T in enumerate(d):
        for a in range(r, n_c):
            for b in range(r, n_c):
                p = a + b - 2 * r + 1
                q[i * n_c + a, i * n_c + b] = math.perm(a, r) * math.perm(b, r) * T**p / p
        rows += [deriv_row(i, 0.0, 0), deriv_row(i, T, 0)]
        rhs += [w[i], w[i + 1]]
        if i < n_seg - 1:
            for k in range(1, r):
                rows.append(deriv_row(i, T, k) - deriv_row(i + 1, 0.0, k))
                rhs.append(0.0)
    for k in range(1, r):
        rows += [deriv_row(0, 0.0, k), deriv_row(n_seg - 1, d[-1], k)]
        rhs += [0.0, 0.0]
    a_eq = np.array(rows)
    kkt = np.block([[2 * q, a_eq.T], [a_eq, np.zeros((len(rows), len(rows)))]])
    sol = np.linalg.solve(kkt, np.concatenate([np.zeros(n_seg * n_c), rhs]))
    return sol[: n_seg * n_c].reshape(n_seg, n_c)


@pytest.mark.parametrize("r", [2, 3, 4])
def test_equals_a_dense_qp_solution(r):
    rng = np.random.default_rng(10 + r)
    w = rng.normal(size=(5, 1)) * 2
    d = rng.uniform(0.7, 1.5, 4)
    poly = minimum_derivative(w, d, order=r)
    reference = dense_qp(w[:, 0], d, r)
    np.testing.assert_allclose(poly.coefficients[:, :, 0], reference, rtol=1e-7, atol=1e-8)


@pytest.mark.parametrize("r", [2, 3, 4, 5])
def test_feasible_perturbations_only_increase_the_cost(r):
    w, d = random_problem(20 + r, n=6)
    poly = minimum_derivative(w, d, order=r)
    best = poly.cost(r)
    # Knot derivatives 1..r-1 at every waypoint; interior ones are free, end ones stay at rest.
    knots = np.stack(
        [np.concatenate([s[:1], e]) for s, e in (poly.knot_values(k) for k in range(1, r))], axis=1
    )
    same = pieces_from_knots(w, d, knots, r)
    assert same.cost(r) == pytest.approx(best, rel=1e-9)
    rng = np.random.default_rng(r)
    for _ in range(20):
        bump = np.zeros_like(knots)
        bump[1:-1] = rng.normal(size=bump[1:-1].shape) * np.abs(knots[1:-1]).mean()
        for eps in (1e-4, 1e-2, 1.0):
            assert pieces_from_knots(w, d, knots + eps * bump, r).cost(r) > best * (1 + 1e-12)


def test_given_boundary_derivatives_are_met():
    w, d = random_problem(3, n=4)
    start = np.array([[1.0, -0.5, 0.2], [0.3, 0.0, 0.1]])  # velocity, acceleration
    end = np.array([[0.0, 2.0, 0.0]])  # velocity only; acceleration, jerk zero
    poly = minimum_derivative(w, d, order=4, start_derivatives=start, end_derivatives=end)
    np.testing.assert_allclose(poly.knot_values(1)[0][0], start[0], atol=1e-10)
    np.testing.assert_allclose(poly.knot_values(2)[0][0], start[1], atol=1e-10)
    np.testing.assert_allclose(poly.knot_values(3)[0][0], 0.0, atol=1e-10)
    np.testing.assert_allclose(poly.knot_values(1)[1][-1], end[0], atol=1e-10)
    np.testing.assert_allclose(poly.knot_values(2)[1][-1], 0.0, atol=1e-10)


def test_bad_input_names_the_item():
    w, d = random_problem(4, n=4)
    with pytest.raises(TrajectoryError, match="at least 2 points"):
        minimum_snap(w[:1], [])
    bad = w.copy()
    bad[2, 1] = np.nan
    with pytest.raises(TrajectoryError, match=r"waypoints\[2\]"):
        minimum_snap(bad, d)
    bad[2, 1] = np.inf
    with pytest.raises(TrajectoryError, match=r"waypoints\[2\]"):
        minimum_snap(bad, d)
    with pytest.raises(TrajectoryError, match=r"durations\[1\] = -1.0"):
        minimum_snap(w, [1.0, -1.0, 1.0])
    with pytest.raises(TrajectoryError, match=r"durations\[0\] = 0.0"):
        minimum_snap(w, [0.0, 1.0, 1.0])
    with pytest.raises(TrajectoryError, match=r"durations\[2\] = nan"):
        minimum_snap(w, [1.0, 1.0, np.nan])
    with pytest.raises(TrajectoryError, match=r"durations has 2 entries .* 3 segments"):
        minimum_snap(w, [1.0, 1.0])
    with pytest.raises(TrajectoryError, match="order must be one of"):
        minimum_derivative(w, d, order=1)
    with pytest.raises(TrajectoryError, match="start_derivatives must be"):
        minimum_derivative(w, d, order=4, start_derivatives=np.zeros((4, 3)))
    with pytest.raises(TrajectoryError, match=r"\(N, 3\)"):
        MinSnapTrajectory.through(w[:, :2], d)
    with pytest.raises(TrajectoryError, match="yaw must be"):
        MinSnapTrajectory.through(w, d, yaw="north")


def test_near_duplicate_waypoints_are_merged_keeping_time_and_ends():
    w = np.array(
        [[0, 0, 0], [1, 0, 0], [1, 0, 1e-9], [2, 1, 0], [3, 1, 0], [3, 1, 1e-8]], dtype=float
    )
    d = np.array([1.0, 0.5, 1.0, 1.0, 0.25])
    merged_w, merged_d = merge_close_waypoints(w, d, tol=1e-6)
    np.testing.assert_array_equal(merged_w, w[[0, 1, 3, 5]])
    np.testing.assert_allclose(merged_d, [1.0, 1.5, 1.25])
    poly = minimum_snap(w, d)
    assert poly.n_segments == 3
    assert poly.duration == pytest.approx(d.sum())
    np.testing.assert_allclose(poly.evaluate(poly.breakpoints), merged_w, atol=1e-12)
    with pytest.raises(TrajectoryError, match="all 3 waypoints lie within"):
        minimum_snap(np.zeros((3, 3)), [1.0, 1.0])


def test_min_snap_trajectory_is_a_reference_with_held_yaw():
    w, d = random_problem(5, n=5)
    traj = MinSnapTrajectory.through(w, d, yaw="hold", initial_yaw=0.7)
    assert isinstance(traj.duration, float)
    ref: Reference = traj
    t = np.linspace(-1, traj.duration + 1, 41)
    out = ref.flat(t)
    assert out.position.shape == (41, 3) and out.yaw.shape == (41,)
    np.testing.assert_allclose(out.yaw, 0.7)
    np.testing.assert_allclose(out.yaw_rate, 0.0)
    np.testing.assert_allclose(out.snap, traj.position.evaluate(t, 4))
    np.testing.assert_allclose(ref.flat(traj.duration + 5.0).position, w[-1], atol=1e-12)
    assert ref.flat(0.3).position.shape == (3,) and np.ndim(ref.flat(0.3).yaw) == 0


def test_velocity_yaw_faces_travel_and_unwraps():
    # A square flown anticlockwise twice: headings 0, π/2, π, 3π/2, 2π, … without a 2π jump.
    square = np.array([[0, 0, 1], [4, 0, 1], [4, 4, 1], [0, 4, 1]], dtype=float)
    w = np.concatenate([square, square, square[:1]])
    traj = MinSnapTrajectory.through(w, np.full(len(w) - 1, 2.0), yaw="velocity")
    yaw_at_knots = traj.yaw_spline.evaluate(traj.position.breakpoints)[:, 0]
    assert yaw_at_knots[0] == pytest.approx(0.0, abs=1e-12)  # faces the first segment (+x)
    assert np.all(np.diff(yaw_at_knots) > 0)  # keeps turning left, never wraps back
    assert yaw_at_knots[-1] == pytest.approx(2 * np.pi - np.pi / 2 + 2 * np.pi, abs=1e-9)
    # Interior waypoints face the trajectory's horizontal velocity there.
    vel = traj.position.evaluate(traj.position.breakpoints[1:-1], 1)
    np.testing.assert_allclose(
        np.unwrap(np.arctan2(vel[:, 1], vel[:, 0])) % (2 * np.pi),
        yaw_at_knots[1:-1] % (2 * np.pi),
        atol=1e-9,
    )
    out = traj.flat(np.array([0.0, traj.duration]))
    np.testing.assert_allclose(out.yaw_rate, 0.0, atol=1e-12)  # at rest at both ends


def test_straight_line_velocity_yaw_is_constant():
    w = np.array([[0, 0, 0], [0, 1, 0], [0, 3, 1]], dtype=float)
    traj = MinSnapTrajectory.through(w, [1.0, 2.0], yaw="velocity")
    np.testing.assert_allclose(traj.flat(np.linspace(0, 3, 13)).yaw, np.pi / 2, atol=1e-12)
