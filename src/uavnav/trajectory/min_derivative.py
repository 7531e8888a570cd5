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
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.linalg import solve_banded

from uavnav.errors import TrajectoryError
from uavnav.trajectory.flat import FlatOutput
from uavnav.trajectory.polynomial import PiecewisePolynomial, falling_factorials, unit_cost_matrix

#: Orders accepted by :func:`minimum_derivative` (2 acceleration, 3 jerk, 4 snap, 5 crackle, 6).
ORDERS = (2, 3, 4, 5, 6)

#: Consecutive waypoints closer than this (metres) are merged into one by default.
MERGE_TOL = 1e-6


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


# -- input checks ---------------------------------------------------------------------------------
def _as_waypoints(waypoints: object, name: str = "waypoints") -> np.ndarray:
    try:
        w = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{name} must be an (N, dim) array of numbers: {exc}") from None
    if w.ndim == 1:
        w = w[:, None]
    if w.ndim != 2 or w.shape[1] < 1:
        raise TrajectoryError(f"{name} must be an (N, dim) array, got shape {w.shape}")
    if w.shape[0] < 2:
        raise TrajectoryError(f"{name} needs at least 2 points, got {w.shape[0]}")
    bad = np.flatnonzero(~np.all(np.isfinite(w), axis=1))
    if bad.size:
        raise TrajectoryError(f"{name}[{bad[0]}] = {w[bad[0]].tolist()} is not finite")
    return w


def _as_durations(durations: object, n_segments: int, name: str = "durations") -> np.ndarray:
    try:
        d = np.asarray(durations, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{name} must be an array of seconds: {exc}") from None
    if d.shape[0] != n_segments:
        raise TrajectoryError(
            f"{name} has {d.shape[0]} entries but the {n_segments + 1} waypoints make "
            f"{n_segments} segments; need one duration per segment"
        )
    bad = np.flatnonzero(~np.isfinite(d) | (d <= 0))
    if bad.size:
        raise TrajectoryError(
            f"{name}[{bad[0]}] = {d[bad[0]]} must be positive and finite (seconds)"
        )
    return d


def _as_order(order: object) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order not in ORDERS:
        raise TrajectoryError(f"order must be one of {list(ORDERS)}, got {order!r}")
    return int(order)


def _as_boundary(value: object, r: int, dim: int, name: str) -> np.ndarray:
    """(r−1, dim) derivatives 1..r−1 at one end; rows not given are zero (rest)."""
    out = np.zeros((r - 1, dim))
    if value is None:
        return out
    v = np.asarray(value, dtype=float)
    if v.ndim == 1:
        v = v[None, :]
    if v.ndim != 2 or v.shape[1] != dim or not 1 <= v.shape[0] <= r - 1:
        raise TrajectoryError(
            f"{name} must be (k, {dim}) with 1 ≤ k ≤ {r - 1}: row i is derivative i+1 "
            f"(velocity, acceleration, …), got shape {v.shape}"
        )
    if not np.all(np.isfinite(v)):
        raise TrajectoryError(f"{name} must be finite, got {v.tolist()}")
    out[: v.shape[0]] = v
    return out


def merge_close_waypoints(
    waypoints: np.ndarray, durations: np.ndarray, tol: float = MERGE_TOL
) -> tuple[np.ndarray, np.ndarray]:
    """Drop waypoints within ``tol`` (metres) of the last kept one; keep the total time.

    A removed segment's time is added to the next kept segment (to the last one at the end), and
    the final waypoint replaces the one it merges into, so start, goal and duration are exact.
    """
    w = np.asarray(waypoints, dtype=float)
    d = np.asarray(durations, dtype=float)
    steps = np.linalg.norm(np.diff(w, axis=0), axis=1)
    if np.all(steps > tol):
        return w, d
    kept = [0]
    new_durations: list[float] = []
    pending = 0.0
    for i in range(1, w.shape[0]):
        pending += d[i - 1]
        if np.linalg.norm(w[i] - w[kept[-1]]) > tol:
            kept.append(i)
            new_durations.append(pending)
            pending = 0.0
    if len(kept) < 2:
        raise TrajectoryError(
            f"all {w.shape[0]} waypoints lie within {tol} m of waypoint 0 {w[0].tolist()}; "
            "a trajectory needs two distinct points"
        )
    if kept[-1] != w.shape[0] - 1:
        kept[-1] = w.shape[0] - 1
        new_durations[-1] += pending
    return w[kept], np.asarray(new_durations)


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
    r = _as_order(order)
    w = _as_waypoints(waypoints)
    d = _as_durations(durations, w.shape[0] - 1)
    start = _as_boundary(start_derivatives, r, w.shape[1], "start_derivatives")
    end = _as_boundary(end_derivatives, r, w.shape[1], "end_derivatives")
    if not (math.isfinite(merge_tol) and merge_tol >= 0):
        raise TrajectoryError(f"merge_tol must be a non-negative distance (m), got {merge_tol}")
    w, d = merge_close_waypoints(w, d, merge_tol)
    return to_local_time(solve_normalised_coefficients(w, d, r, start, end), d)


def minimum_snap(
    waypoints: np.ndarray, durations: np.ndarray, merge_tol: float = MERGE_TOL
) -> PiecewisePolynomial:
    """Minimum-snap (r = 4, degree 7) rest-to-rest trajectory through ``waypoints``."""
    return minimum_derivative(waypoints, durations, order=4, merge_tol=merge_tol)


# -- the reference a controller tracks ------------------------------------------------------------
YawMode = Literal["hold", "velocity"]


def travel_headings(
    position: PiecewisePolynomial, waypoints: np.ndarray, hold: float
) -> np.ndarray:
    """Heading (rad, from +x toward +y) of the direction of travel at every waypoint, unwrapped.

    Interior waypoints use the trajectory's horizontal velocity there; the ends (at rest) and any
    point moving vertically fall back to the neighbouring chords, then to the previous heading.
    """
    start, _ = position.knot_values(1)
    _, end = position.knot_values(1)
    velocity = np.concatenate([start[:1], start[1:], end[-1:]], axis=0)[:, :2]
    chords = np.diff(waypoints[:, :2], axis=0)
    unit = chords / np.maximum(np.linalg.norm(chords, axis=1, keepdims=True), 1e-300)
    unit[np.linalg.norm(chords, axis=1) < 1e-9] = 0.0
    fallback = np.zeros_like(velocity)
    fallback[:-1] += unit
    fallback[1:] += unit
    headings = np.empty(waypoints.shape[0])
    previous = hold
    scale = max(float(np.max(np.abs(velocity))), 1e-12)
    for k in range(waypoints.shape[0]):
        v = velocity[k]
        if np.linalg.norm(v) <= 1e-9 * scale:
            v = fallback[k]
        heading = math.atan2(v[1], v[0]) if np.linalg.norm(v) > 1e-9 else previous
        headings[k] = heading
        previous = heading
    return np.unwrap(headings)


@dataclass(frozen=True, eq=False)
class MinSnapTrajectory:
    """A minimum-snap position spline plus a separate yaw spline: a :class:`Reference`.

    Build it with :meth:`through`; it is then a pure function of time (``flat(t)``).
    """

    position: PiecewisePolynomial
    """Degree-7 (for r = 4) position pieces, metres."""
    yaw_spline: PiecewisePolynomial
    """Yaw (rad, dim 1) on the same breakpoints as ``position``."""
    waypoints: np.ndarray
    """(S+1, 3) waypoints actually used (after merging near duplicates), metres."""

    @classmethod
    def through(
        cls,
        waypoints: np.ndarray,
        durations: np.ndarray,
        yaw: YawMode = "hold",
        initial_yaw: float = 0.0,
        order: int = 4,
        merge_tol: float = MERGE_TOL,
    ) -> MinSnapTrajectory:
        """Solve the position spline and the yaw spline through 3D ``waypoints``.

        ``yaw="hold"`` keeps ``initial_yaw``; ``"velocity"`` faces the direction of travel at every
        waypoint, unwrapped and joined by a minimum-acceleration (r = 2) spline, at rest at the
        ends (its start faces the first segment).
        """
        w = _as_waypoints(waypoints)
        if w.shape[1] != 3:
            raise TrajectoryError(f"waypoints must be (N, 3) metres, got shape {w.shape}")
        d = _as_durations(durations, w.shape[0] - 1)
        if yaw not in ("hold", "velocity"):
            raise TrajectoryError(f"yaw must be 'hold' or 'velocity', got {yaw!r}")
        if not math.isfinite(initial_yaw):
            raise TrajectoryError(f"initial_yaw must be finite (rad), got {initial_yaw}")
        position = minimum_derivative(w, d, order=order, merge_tol=merge_tol)
        w, d = merge_close_waypoints(w, d, merge_tol)
        if yaw == "hold":
            coeffs = np.zeros((position.n_segments, 1, 1))
            coeffs[:, 0, 0] = initial_yaw
            yaw_spline = PiecewisePolynomial(coeffs, d)
        else:
            headings = travel_headings(position, w, initial_yaw)
            zero = np.zeros((1, 1))
            coeffs = solve_normalised_coefficients(headings[:, None], d, 2, zero, zero)
            yaw_spline = to_local_time(coeffs, d)
        w = w.copy()
        w.setflags(write=False)
        return cls(position=position, yaw_spline=yaw_spline, waypoints=w)

    @property
    def duration(self) -> float:
        return self.position.duration

    @property
    def durations(self) -> np.ndarray:
        return self.position.durations

    def flat(self, t: float | np.ndarray) -> FlatOutput:
        """Flat outputs at time(s) ``t``; held at the end state outside [0, duration]."""
        p = self.position
        y = self.yaw_spline
        return FlatOutput(
            position=p.evaluate(t, 0),
            velocity=p.evaluate(t, 1),
            acceleration=p.evaluate(t, 2),
            jerk=p.evaluate(t, 3),
            snap=p.evaluate(t, 4),
            yaw=y.evaluate(t, 0)[..., 0],
            yaw_rate=y.evaluate(t, 1)[..., 0],
            yaw_acceleration=y.evaluate(t, 2)[..., 0],
        )

    def snap_cost(self) -> float:
        return self.position.snap_cost()

    def time_scaled(self, factor: float) -> MinSnapTrajectory:
        """The same path ``factor`` times slower (for rest-to-rest ends, still minimum snap)."""
        return MinSnapTrajectory(
            position=self.position.time_scaled(factor),
            yaw_spline=self.yaw_spline.time_scaled(factor),
            waypoints=self.waypoints,
        )
