"""Segment durations: a trapezoidal first guess, then a descent on cost + weight × time.

The first guess gives each segment the time a rest-to-rest trapezoidal velocity profile needs
(accelerate at ``a_max`` to ``v_max``, cruise, brake). A minimum-snap spline through those times
is smoother than the trapezoid and its peak speed can exceed ``v_max`` (up to 35/16 of the mean
speed of a segment); :func:`uavnav.trajectory.safety.stretch_until_feasible` settles the limits.

:func:`optimize_durations` then lowers ``J(T) + w·ΣT``. By the envelope theorem the derivative of
the optimal cost ``J`` with respect to ``T_i`` is the partial derivative of segment ``i``'s cost
with its end data (positions and derivatives 1..r−1, which the optimum fixes) held constant, a
closed form, so a gradient costs one solve.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from uavnav.errors import TrajectoryError
from uavnav.trajectory.inputs import MERGE_TOL, as_durations, as_order, as_waypoints
from uavnav.trajectory.min_derivative import hermite_basis, minimum_derivative
from uavnav.trajectory.polynomial import PiecewisePolynomial


def _positive(value: float, name: str, unit: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise TrajectoryError(f"{name} must be positive and finite ({unit}), got {value}")
    return value


def trapezoidal_duration(length: np.ndarray, v_max: float, a_max: float) -> np.ndarray:
    """Rest-to-rest time (s) over ``length`` m with speed ≤ v_max and |acceleration| ≤ a_max."""
    length = np.asarray(length, dtype=float)
    ramp = v_max**2 / a_max  # distance spent accelerating and braking to v_max
    return np.where(
        length >= ramp,
        length / v_max + v_max / a_max,
        2.0 * np.sqrt(np.maximum(length, 0.0) / a_max),
    )


def trapezoidal_durations(waypoints: np.ndarray, v_max: float, a_max: float) -> np.ndarray:
    """(N−1,) seconds: each segment flown rest-to-rest with a trapezoidal speed profile."""
    w = as_waypoints(waypoints)
    v_max = _positive(v_max, "v_max", "m/s")
    a_max = _positive(a_max, "a_max", "m/s²")
    lengths = np.linalg.norm(np.diff(w, axis=0), axis=1)
    short = np.flatnonzero(lengths <= MERGE_TOL)
    if short.size:
        i = int(short[0])
        raise TrajectoryError(
            f"segment {i} (waypoints {i}→{i + 1}, {w[i].tolist()}) has length {lengths[i]:.3g} m; "
            "remove the repeated waypoint (a duplicated row of the waypoints file)"
        )
    return trapezoidal_duration(lengths, v_max, a_max)


def cost_gradient(poly: PiecewisePolynomial, r: int) -> np.ndarray:
    """(S,) ∂J/∂T_i of the optimal cost J = ∫‖p^(r)‖² for a spline solved at its durations."""
    _, m = hermite_basis(r)
    t = poly.durations
    k = np.tile(np.arange(r), 2)
    ends = [poly.knot_values(j) for j in range(r)]
    e = np.concatenate(
        [np.stack([s for s, _ in ends], axis=1), np.stack([f for _, f in ends], axis=1)], axis=1
    )  # (S, 2r, dim): [p, p', …] at the start, then at the end of each segment
    power = k[:, None] + k[None, :] - 2 * r  # exponent of T in the derivative
    weights = (power + 1)[None] * m[None] * t[:, None, None] ** power[None]
    return np.einsum("sad,sab,sbd->s", e, weights, e)


class TimingResult(NamedTuple):
    """What :func:`optimize_durations` found."""

    durations: np.ndarray
    """(S,) seconds."""
    objective: float
    """J + time_weight·ΣT at the returned durations."""
    initial_objective: float
    """The same at the given durations."""
    iterations: int
    """Accepted descent steps."""


def optimize_durations(
    waypoints: np.ndarray,
    durations: np.ndarray,
    order: int = 4,
    time_weight: float = 1.0,
    total_fixed: bool = False,
    max_iterations: int = 100,
    rtol: float = 1e-9,
) -> TimingResult:
    """Lower ``∫‖p^(r)‖² + time_weight·ΣT`` over the durations by projected gradient descent.

    Steps are preconditioned by T_i² (relative changes), kept so every duration stays above half
    its current value, projected onto ΣT = const when ``total_fixed`` (the time term is then a
    constant), and accepted only when they decrease the objective (Armijo backtracking), so the
    objective never increases. ``time_weight`` is in cost units per second (m²/s⁸ for snap).
    """
    r = as_order(order)
    w = as_waypoints(waypoints)
    t = as_durations(durations, w.shape[0] - 1)
    weight = float(time_weight)
    if not (math.isfinite(weight) and weight >= 0):
        raise TrajectoryError(f"time_weight must be non-negative and finite, got {time_weight}")
    if not total_fixed and weight == 0:
        raise TrajectoryError(
            "time_weight = 0 with a free total time has no minimum (the cost falls as time grows);"
            " give a positive time_weight or total_fixed=True"
        )
    steps = np.linalg.norm(np.diff(w, axis=0), axis=1)
    if np.any(steps <= MERGE_TOL):
        i = int(np.flatnonzero(steps <= MERGE_TOL)[0])
        raise TrajectoryError(
            f"waypoints {i} and {i + 1} coincide ({w[i].tolist()}); remove the repeated one "
            "(a duplicated row of the waypoints file)"
        )

    def objective(t: np.ndarray) -> tuple[float, PiecewisePolynomial]:
        poly = minimum_derivative(w, t, order=r, merge_tol=0.0)
        return poly.cost(r) + weight * float(t.sum()), poly

    f, poly = objective(t)
    f0 = f
    accepted = 0
    for _ in range(max_iterations):
        g = cost_gradient(poly, r) + weight
        precond = t**2
        lam = float(precond @ g / precond.sum()) if total_fixed else 0.0
        d = -precond * (g - lam) / max(f, 1e-300)
        slope = float(g @ d)
        if slope >= 0 or not np.any(d):
            break
        shrinking = d < 0
        alpha = 1.0
        if shrinking.any():  # keep every duration above half its current value
            alpha = min(alpha, 0.5 * float(np.min(t[shrinking] / -d[shrinking])))
        improved = False
        while alpha > 1e-12:
            t_new = t + alpha * d
            if total_fixed:  # remove the rounding drift of the sum
                t_new *= t.sum() / t_new.sum()
            f_new, poly_new = objective(t_new)
            if f_new <= f + 1e-4 * alpha * slope:
                improved = True
                break
            alpha *= 0.5
        if not improved:
            break
        decrease = f - f_new
        t, f, poly = t_new, f_new, poly_new
        accepted += 1
        if decrease <= rtol * abs(f):
            break
    return TimingResult(durations=t, objective=f, initial_objective=f0, iterations=accepted)
