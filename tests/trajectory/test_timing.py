"""Segment timing: trapezoidal profile numbers, the analytic cost gradient, the descent."""

from __future__ import annotations

import numpy as np
import pytest

from uavnav.errors import TrajectoryError
from uavnav.trajectory.min_derivative import minimum_derivative
from uavnav.trajectory.timing import (
    cost_gradient,
    optimize_durations,
    trapezoidal_duration,
    trapezoidal_durations,
)


def test_trapezoid_hand_worked():
    # v = 2, a = 1: reaching v takes 2 s and 2 m, braking the same (ramp 4 m).
    np.testing.assert_allclose(trapezoidal_duration([10.0, 4.0, 1.0], 2.0, 1.0), [7.0, 4.0, 2.0])
    w = np.array([[0, 0, 0], [6, 8, 0], [6, 8, 1]], dtype=float)  # lengths 10 and 1
    np.testing.assert_allclose(trapezoidal_durations(w, 2.0, 1.0), [7.0, 2.0])


def test_trapezoid_is_continuous_at_the_ramp_length():
    ramp = 2.0**2 / 1.5
    below, above = trapezoidal_duration([ramp * (1 - 1e-9), ramp * (1 + 1e-9)], 2.0, 1.5)
    assert below == pytest.approx(above, rel=1e-8)


def test_trapezoid_bad_input():
    w = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0]], dtype=float)
    with pytest.raises(TrajectoryError, match=r"segment 1 \(waypoints 1→2"):
        trapezoidal_durations(w, 1.0, 1.0)
    with pytest.raises(TrajectoryError, match="v_max must be positive"):
        trapezoidal_durations(w[:2], 0.0, 1.0)
    with pytest.raises(TrajectoryError, match="a_max must be positive"):
        trapezoidal_durations(w[:2], 1.0, np.nan)


@pytest.mark.parametrize("r", [2, 3, 4, 5])
def test_cost_gradient_matches_finite_differences(r):
    rng = np.random.default_rng(r)
    w, t = rng.normal(size=(6, 3)), rng.uniform(0.6, 2.0, 5)
    grad = cost_gradient(minimum_derivative(w, t, order=r), r)
    for i in range(5):
        h = 1e-5 * t[i]
        up, down = t.copy(), t.copy()
        up[i] += h
        down[i] -= h
        fd = (
            minimum_derivative(w, up, order=r).cost(r)
            - minimum_derivative(w, down, order=r).cost(r)
        ) / (2 * h)
        assert grad[i] == pytest.approx(fd, rel=1e-5)


def test_single_segment_reaches_the_analytic_optimum():
    # J(T) = J(1)·T⁻⁷ for one rest-to-rest piece, so J + wT is least at T* = (7 J(1) / w)^(1/8).
    w = np.array([[0, 0, 0], [2, 1, 0]], dtype=float)
    j1 = minimum_derivative(w, [1.0]).cost(4)
    result = optimize_durations(w, [1.0], time_weight=5.0, rtol=1e-14, max_iterations=500)
    assert result.durations[0] == pytest.approx((7 * j1 / 5.0) ** 0.125, rel=1e-4)


@pytest.mark.parametrize("total_fixed", [False, True])
def test_descent_never_increases_the_objective(total_fixed):
    rng = np.random.default_rng(7)
    w = rng.normal(scale=3.0, size=(8, 3))
    t0 = trapezoidal_durations(w, 2.0, 2.0)
    result = optimize_durations(w, t0, time_weight=1.0, total_fixed=total_fixed)
    cost = minimum_derivative(w, result.durations).snap_cost()
    # The time term counts even when the total is fixed (it is then a constant).
    assert result.objective == pytest.approx(cost + result.durations.sum(), rel=1e-12)
    assert result.initial_objective == pytest.approx(
        minimum_derivative(w, t0).snap_cost() + t0.sum(), rel=1e-12
    )
    assert result.objective < result.initial_objective and result.iterations > 0
    assert np.all(result.durations > 0)
    if total_fixed:
        assert result.durations.sum() == pytest.approx(t0.sum(), rel=1e-12)
    # Each objective after fewer iterations is no lower: the sequence is monotone.
    previous = result.initial_objective
    for n in (1, 3, 10):
        partial = optimize_durations(
            w, t0, time_weight=1.0, total_fixed=total_fixed, max_iterations=n
        )
        assert partial.objective <= previous and partial.objective >= result.objective
        previous = partial.objective


def test_optimize_bad_input():
    w = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], dtype=float)
    with pytest.raises(TrajectoryError, match="time_weight = 0"):
        optimize_durations(w, [1.0, 1.0], time_weight=0.0)
    with pytest.raises(TrajectoryError, match="time_weight must be"):
        optimize_durations(w, [1.0, 1.0], time_weight=-1.0)
    with pytest.raises(TrajectoryError, match="waypoints 1 and 2 coincide"):
        optimize_durations(w[[0, 1, 1]], [1.0, 1.0])
