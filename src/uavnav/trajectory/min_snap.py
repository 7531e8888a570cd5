"""The reference a controller tracks: a minimum-snap position spline and a yaw spline.

:class:`MinSnapTrajectory` is what ``uavnav fly`` and ``uavnav trajectory`` build through
pruned waypoints: the position from :func:`~uavnav.trajectory.min_derivative.minimum_derivative`
(snap by default), the yaw either held or turned to face the direction of travel, both on the
same breakpoints, evaluated as flat outputs (:class:`~uavnav.trajectory.flat.FlatOutput`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from uavnav.errors import TrajectoryError
from uavnav.trajectory.flat import FlatOutput
from uavnav.trajectory.inputs import MERGE_TOL, as_durations, as_waypoints, merge_close_waypoints
from uavnav.trajectory.min_derivative import (
    minimum_derivative,
    solve_normalised_coefficients,
    to_local_time,
)
from uavnav.trajectory.polynomial import PiecewisePolynomial

#: How the yaw follows the path: held at its initial value, or facing the direction of travel.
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
    """A minimum-snap position spline plus a separate yaw spline: a
    :class:`~uavnav.trajectory.flat.Reference`.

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
        start_derivatives: np.ndarray | None = None,
    ) -> MinSnapTrajectory:
        """Solve the position spline and the yaw spline through 3D ``waypoints``.

        ``yaw="hold"`` keeps ``initial_yaw``; ``"velocity"`` faces the direction of travel at every
        waypoint, unwrapped and joined by a minimum-acceleration (r = 2) spline, at rest at the
        ends (its start faces the first segment).

        ``start_derivatives`` (k, 3), row i derivative i+1 (velocity, acceleration, jerk for
        r = 4), starts the spline from a moving state instead of rest: a segment re-solved from
        where another reference is, continuous with it through derivative r − 1 (receding-horizon
        replanning, :mod:`uavnav.flight.receding_horizon`). The end is at rest either way.
        """
        w = as_waypoints(waypoints)
        if w.shape[1] != 3:
            raise TrajectoryError(f"waypoints must be (N, 3) metres, got shape {w.shape}")
        d = as_durations(durations, w.shape[0] - 1)
        if yaw not in ("hold", "velocity"):
            raise TrajectoryError(f"yaw must be 'hold' or 'velocity', got {yaw!r}")
        if not math.isfinite(initial_yaw):
            raise TrajectoryError(f"initial_yaw must be finite (rad), got {initial_yaw}")
        position = minimum_derivative(
            w, d, order=order, start_derivatives=start_derivatives, merge_tol=merge_tol
        )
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
        """The same path ``factor`` times slower (for rest-to-rest ends, still minimum snap; a
        moving start's derivatives shrink with it, so re-solve such a spline instead)."""
        return MinSnapTrajectory(
            position=self.position.time_scaled(factor),
            yaw_spline=self.yaw_spline.time_scaled(factor),
            waypoints=self.waypoints,
        )
