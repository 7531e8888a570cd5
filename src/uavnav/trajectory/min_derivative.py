"""Minimum-derivative splines through waypoints, solved as one banded linear system.

Minimising ``∫‖dʳp/dtʳ‖² dt`` through fixed waypoints at fixed times gives pieces of degree
``2r−1`` that are continuous through derivative ``2r−2`` at every interior waypoint (the
Euler–Lagrange conditions), with derivatives 1..r−1 prescribed at the two ends. Those conditions
are a square linear system in the coefficients, ordered segment by segment, whose matrix is banded
(3r−1 diagonals on each side): ``scipy.linalg.solve_banded`` solves it for all axes at once in
time linear in the number of segments. Each piece is written in normalised time ``s = τ/T`` and
continuity rows are scaled by the shorter neighbouring duration, so segments of very different
durations stay well conditioned. Solving the optimality conditions directly, rather than the
normal equations of the free knot derivatives, keeps the derivative jumps at rounding level
(about 1e-11 relative for r = 4 with durations spread 25×).

:func:`hermite_basis` and :func:`pieces_from_knots` give the other parametrisation, by position and
derivatives 1..r−1 at every waypoint: the cost's Hessian and gradient in those variables are what
:mod:`uavnav.trajectory.timing` differentiates.

The inputs are checked by :mod:`uavnav.trajectory.inputs`; the reference a controller tracks,
built on these splines, is :class:`uavnav.trajectory.min_snap.MinSnapTrajectory`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.linalg import solve_banded

from uavnav.errors import TrajectoryError
from uavnav.trajectory.inputs import (
    MERGE_TOL,
    as_boundary,
    as_durations,
    as_order,
    as_waypoints,
    merge_close_waypoints,
)
from uavnav.trajectory.polynomial import PiecewisePolynomial, falling_factorials, unit_cost_matrix


@functools.cache
def hermite_basis(r: int) -> tuple[np.ndarray, np.ndarray]:
    """(B, M) for pieces of degree 2r−1 on the unit interval.

    ``a = B @ y`` maps end data ``y = [q(0), q'(0), …, q^(r−1)(0), q(1), …, q^(r−1)(1)]`` to the
    ascending monomial coefficients of q; ``yᵀ M y = ∫₀¹ (q^(r))² ds``.
    """
    degree = 2 * r - 1
    a = np.zeros((2 * r, 2 * r))
    for k in range(r):
        a[k, k] = math.factorial(k)
        a[r + k, :] = falling_factorials(degree, k)
    b = np.linalg.inv(a)
    m = b.T @ unit_cost_matrix(degree, r) @ b
    m = 0.5 * (m + m.T)
    b.setflags(write=False)
    m.setflags(write=False)
    return b, m


# -- the solve ------------------------------------------------------------------------------------
def solve_normalised_coefficients(
    waypoints: np.ndarray,
    durations: np.ndarray,
    r: int,
    start: np.ndarray,
    end: np.ndarray,
) -> np.ndarray:
    """(S, 2r, dim) coefficients in normalised time s = τ/T of the optimal spline.

    Rows, segment by segment: the start conditions (position and derivatives 1..r−1), then per
    interior waypoint the two position conditions and continuity of derivatives 1..2r−2, then the
    end conditions. Continuity rows are scaled by ``h^k`` with h the shorter neighbouring
    duration, so every entry is O(1). The matrix is banded (3r−1 diagonals each side).
    """
    n_knots, dim = waypoints.shape
    n_seg = n_knots - 1
    n_coef = 2 * r
    n = n_coef * n_seg
    degree = n_coef - 1
    at_zero = np.zeros((n_coef - 1, n_coef))  # derivative k (row) of s^j (col) at s = 0
    at_one = np.zeros((n_coef - 1, n_coef))  # ... at s = 1
    for k in range(n_coef - 1):
        at_zero[k, k] = math.factorial(k)
        at_one[k] = falling_factorials(degree, k)
    bw = 3 * r - 1
    ab = np.zeros((2 * bw + 1, n))
    rhs = np.zeros((n, dim))

    def put(row: int | np.ndarray, col0: int | np.ndarray, values: np.ndarray) -> None:
        # values (..., n_coef) at columns col0..col0+n_coef-1 of the given row(s)
        cols = np.asarray(col0)[..., None] + np.arange(n_coef)
        rows = np.broadcast_to(np.asarray(row)[..., None], cols.shape)
        ab[bw + rows - cols, cols] = values

    # Start: position and derivatives 1..r-1 of segment 0 at s = 0 (scaled by T0^k).
    t0, t_last = durations[0], durations[-1]
    for k in range(r):
        put(k, 0, at_zero[k])
        rhs[k] = waypoints[0] if k == 0 else start[k - 1] * t0**k
    # Interior waypoints i+1 between segments i and i+1.
    n_inner = n_seg - 1
    if n_inner:
        seg = np.arange(n_inner)
        base = r + n_coef * seg
        t_left, t_right = durations[:-1], durations[1:]
        h = np.minimum(t_left, t_right)
        put(base, n_coef * seg, np.broadcast_to(at_one[0], (n_inner, n_coef)))
        rhs[base] = waypoints[1:-1]
        put(base + 1, n_coef * (seg + 1), np.broadcast_to(at_zero[0], (n_inner, n_coef)))
        rhs[base + 1] = waypoints[1:-1]
        for k in range(1, n_coef - 1):
            row = base + 1 + k
            left = (h / t_left)[:, None] ** k * at_one[k][None, :]
            right = -((h / t_right)[:, None] ** k) * at_zero[k][None, :]
            # Two puts on one row: the left block then the right block (different columns).
            put(row, n_coef * seg, left)
            put(row, n_coef * (seg + 1), right)
    # End: position and derivatives 1..r-1 of the last segment at s = 1.
    last = n_coef * (n_seg - 1)
    for k in range(r):
        row = n - r + k
        put(row, last, at_one[k])
        rhs[row] = waypoints[-1] if k == 0 else end[k - 1] * t_last**k
    try:
        a = solve_banded((bw, bw), ab, rhs, check_finite=False)
    except np.linalg.LinAlgError as exc:  # only for degenerate, wildly scaled durations
        raise TrajectoryError(
            f"the minimum-derivative system is numerically singular ({exc}); check that the "
            "durations are not wildly different in scale"
        ) from None
    return a.reshape(n_seg, n_coef, dim)


def to_local_time(normalised: np.ndarray, durations: np.ndarray) -> PiecewisePolynomial:
    """Coefficients in s = τ/T to coefficients in local time τ (seconds)."""
    powers = durations[:, None] ** np.arange(normalised.shape[1])[None, :]
    return PiecewisePolynomial(normalised / powers[:, :, None], durations)


def segment_end_data(waypoints: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """(S, 2r, dim) end data [p, p', …, p^(r−1)] at both ends of every segment."""
    full = np.concatenate([waypoints[:, None, :], knots], axis=1)  # (N, r, dim)
    return np.concatenate([full[:-1], full[1:]], axis=1)


def pieces_from_knots(
    waypoints: np.ndarray, durations: np.ndarray, knots: np.ndarray, r: int
) -> PiecewisePolynomial:
    """The Hermite pieces through the given end data, in ascending powers of local time."""
    b, _ = hermite_basis(r)
    powers = np.tile(np.arange(r), 2)
    y = segment_end_data(waypoints, knots) * (durations[:, None] ** powers[None, :])[:, :, None]
    a = np.einsum("ab,sbd->sad", b, y)  # normalised-time coefficients
    c = a / (durations[:, None] ** np.arange(2 * r)[None, :])[:, :, None]
    return PiecewisePolynomial(c, durations)


def minimum_derivative(
    waypoints: np.ndarray,
    durations: np.ndarray,
    order: int = 4,
    start_derivatives: np.ndarray | None = None,
    end_derivatives: np.ndarray | None = None,
    merge_tol: float = MERGE_TOL,
) -> PiecewisePolynomial:
    """The piecewise polynomial of degree 2r−1 through ``waypoints`` minimising ∫‖dʳp/dtʳ‖².

    ``waypoints`` (N, dim) are reached at the cumulative ``durations`` (N−1,) seconds. The ends are
    at rest (derivatives 1..r−1 zero) unless ``start_derivatives``/``end_derivatives`` give them:
    shape (k, dim), row i holding derivative i+1, unspecified higher ones zero. Consecutive
    waypoints within ``merge_tol`` metres are merged (:func:`merge_close_waypoints`), so the result
    may have fewer segments than ``durations`` but keeps the total time.
    """
    r = as_order(order)
    w = as_waypoints(waypoints)
    d = as_durations(durations, w.shape[0] - 1)
    start = as_boundary(start_derivatives, r, w.shape[1], "start_derivatives")
    end = as_boundary(end_derivatives, r, w.shape[1], "end_derivatives")
    if not (math.isfinite(merge_tol) and merge_tol >= 0):
        raise TrajectoryError(f"merge_tol must be a non-negative distance (m), got {merge_tol}")
    w, d = merge_close_waypoints(w, d, merge_tol)
    return to_local_time(solve_normalised_coefficients(w, d, r, start, end), d)


def minimum_snap(
    waypoints: np.ndarray, durations: np.ndarray, merge_tol: float = MERGE_TOL
) -> PiecewisePolynomial:
    """Minimum-snap (r = 4, degree 7) rest-to-rest trajectory through ``waypoints``."""
    return minimum_derivative(waypoints, durations, order=4, merge_tol=merge_tol)
