"""PiecewisePolynomial: hand-worked values, clamping, exact cost against quadrature."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate

from uavnav.errors import TrajectoryError
from uavnav.trajectory.polynomial import PiecewisePolynomial


def two_pieces() -> PiecewisePolynomial:
    # Segment 0 on [0, 2]: 1 + 2τ + 3τ²; segment 1 on [2, 3]: 17 + 14τ (continuous at t = 2).
    coeffs = np.zeros((2, 3, 1))
    coeffs[0, :, 0] = [1, 2, 3]
    coeffs[1, :, 0] = [17, 14, 0]
    return PiecewisePolynomial(coeffs, [2.0, 1.0])


def test_hand_worked_values_and_derivatives():
    p = two_pieces()
    assert p.duration == 3.0
    np.testing.assert_allclose(p.breakpoints, [0, 2, 3])
    t = np.array([0.0, 1.0, 2.0, 2.5, 3.0])
    np.testing.assert_allclose(p.evaluate(t)[:, 0], [1, 6, 17, 24, 31])
    np.testing.assert_allclose(p.evaluate(t, 1)[:, 0], [2, 8, 14, 14, 14])
    np.testing.assert_allclose(p.evaluate(t, 2)[:, 0], [6, 6, 0, 0, 0])
    np.testing.assert_allclose(p.evaluate(t, 3)[:, 0], 0)


def test_clamped_outside_the_interval():
    p = two_pieces()
    np.testing.assert_allclose(p.evaluate([-1.0, 5.0])[:, 0], [1, 31])
    np.testing.assert_allclose(p.evaluate([-1.0, 5.0], 1)[:, 0], [0, 0])
    np.testing.assert_allclose(p.evaluate([-1.0, 5.0], 2)[:, 0], [0, 0])


def test_shapes_follow_the_time_array():
    p = PiecewisePolynomial(np.ones((3, 4, 2)), [1, 1, 1])
    assert p.evaluate(0.5).shape == (2,)
    assert p.evaluate(np.zeros((4, 5))).shape == (4, 5, 2)


def test_knot_values_match_evaluation():
    rng = np.random.default_rng(0)
    p = PiecewisePolynomial(rng.normal(size=(3, 6, 2)), [0.5, 1.5, 2.0])
    for k in range(4):
        start, end = p.knot_values(k)
        np.testing.assert_allclose(start[1:], p.evaluate(p.breakpoints[1:-1], k), atol=1e-12)
        for i in range(3):
            expected = np.polynomial.polynomial.polyval(
                p.durations[i], np.polynomial.polynomial.polyder(p.coefficients[i], k)
            )
            np.testing.assert_allclose(end[i], expected, rtol=1e-12)


def test_cost_hand_worked():
    # p = τ² on [0, T]: ∫(p'')² = 4T, ∫(p')² = 4T³/3, ∫p² = T⁵/5.
    coeffs = np.zeros((1, 3, 1))
    coeffs[0, 2, 0] = 1.0
    p = PiecewisePolynomial(coeffs, [3.0])
    assert p.cost(2) == pytest.approx(12.0, rel=1e-14)
    assert p.cost(1) == pytest.approx(4 * 27 / 3, rel=1e-14)
    assert p.cost(0) == pytest.approx(3.0**5 / 5, rel=1e-14)
    assert p.cost(3) == 0.0


@pytest.mark.parametrize("r", [0, 1, 2, 3, 4])
def test_cost_matches_quadrature(r):
    rng = np.random.default_rng(r)
    p = PiecewisePolynomial(rng.normal(size=(4, 8, 3)), rng.uniform(0.3, 2.5, 4))
    quad = 0.0
    for i in range(p.n_segments):
        a, b = p.breakpoints[i], p.breakpoints[i + 1]
        quad += integrate.quad(
            lambda t: float(np.sum(p.evaluate(t, r) ** 2)), a, b, epsabs=0, epsrel=1e-13
        )[0]
    assert p.cost(r) == pytest.approx(quad, rel=1e-10)
    if r == 4:
        assert p.snap_cost() == p.cost(4)


def test_time_scaled_is_the_same_path_slower():
    rng = np.random.default_rng(1)
    p = PiecewisePolynomial(rng.normal(size=(3, 8, 3)), [1.0, 2.0, 0.5])
    q = p.time_scaled(2.5)
    t = np.linspace(0, p.duration, 17)
    np.testing.assert_allclose(q.duration, 2.5 * p.duration)
    np.testing.assert_allclose(q.evaluate(2.5 * t), p.evaluate(t), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(q.evaluate(2.5 * t, 2), p.evaluate(t, 2) / 2.5**2, atol=1e-12)
    assert q.cost(4) == pytest.approx(p.cost(4) * 2.5**-7, rel=1e-12)


def test_with_degree_pads_zeros():
    p = two_pieces().with_degree(7)
    assert p.degree == 7
    np.testing.assert_allclose(p.evaluate([0.5, 2.5]), two_pieces().evaluate([0.5, 2.5]))
    with pytest.raises(TrajectoryError, match="lower the degree"):
        p.with_degree(3)


def test_bad_input_names_the_item():
    with pytest.raises(TrajectoryError, match=r"durations\[1\] = 0.0"):
        PiecewisePolynomial(np.ones((2, 3, 1)), [1.0, 0.0])
    with pytest.raises(TrajectoryError, match="one duration per segment"):
        PiecewisePolynomial(np.ones((2, 3, 1)), [1.0])
    with pytest.raises(TrajectoryError, match="segments, degree"):
        PiecewisePolynomial(np.ones((2, 3)), [1.0, 1.0])
    with pytest.raises(TrajectoryError, match="segment 1 are not finite"):
        PiecewisePolynomial(np.array([[[1.0]], [[np.nan]]]), [1.0, 1.0])
    with pytest.raises(TrajectoryError, match="derivative"):
        two_pieces().evaluate(0.0, derivative=-1)
