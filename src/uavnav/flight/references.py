"""Analytic references (hover, smooth step, circle) that implement the ``Reference`` protocol.

They give the controller and the simulator exact flat outputs to be tested against, and the
tracking bench its circle. All derivatives are closed-form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavnav.errors import TrajectoryError
from uavnav.trajectory.flat import FlatOutput


def _vector3(value: object, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise TrajectoryError(f"{name} must be 3 finite numbers (m), got {value!r}")
    return arr


def _positive(value: float, name: str) -> float:
    if not np.isfinite(value) or value <= 0:
        raise TrajectoryError(f"{name} must be a positive number, got {value!r}")
    return float(value)


def _constant(t: np.ndarray, position: np.ndarray, yaw: float) -> FlatOutput:
    shape = np.shape(t)
    zeros3 = np.zeros((*shape, 3))
    zeros = np.zeros(shape)
    return FlatOutput(
        position=np.broadcast_to(position, (*shape, 3)).copy(),
        velocity=zeros3,
        acceleration=zeros3.copy(),
        jerk=zeros3.copy(),
        snap=zeros3.copy(),
        yaw=np.full(shape, yaw),
        yaw_rate=zeros,
        yaw_acceleration=zeros.copy(),
    )


@dataclass(frozen=True)
class Hover:
    """Stay at ``position`` with heading ``yaw`` for ``duration`` seconds."""

    position: tuple[float, float, float] = (0.0, 0.0, 1.0)
    duration: float = 2.0
    yaw: float = 0.0

    def flat(self, t: float | np.ndarray) -> FlatOutput:
        return _constant(np.asarray(t, dtype=float), _vector3(self.position, "position"), self.yaw)


#: s(τ) = Σ c_k τ^k on [0, 1]: s(0) = 0, s(1) = 1 and derivatives 1 to 4 zero at both ends.
_SMOOTHSTEP9 = np.array([0, 0, 0, 0, 0, 126, -420, 540, -315, 70], dtype=float)


@dataclass(frozen=True)
class SmoothStep:
    """Rest-to-rest move from ``start`` to ``end`` along a straight line in ``duration`` seconds,
    along the 9th-order polynomial whose velocity, acceleration, jerk and snap vanish at both
    ends (so the thrust and body rates are continuous)."""

    start: tuple[float, float, float] = (0.0, 0.0, 1.0)
    end: tuple[float, float, float] = (1.0, 0.0, 1.0)
    duration: float = 3.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _vector3(self.start, "start")
        _vector3(self.end, "end")
        _positive(self.duration, "duration")

    def flat(self, t: float | np.ndarray) -> FlatOutput:
        t = np.asarray(t, dtype=float)
        tau = np.clip(t / self.duration, 0.0, 1.0)
        inside = (t > 0) & (t < self.duration)
        coeffs = _SMOOTHSTEP9
        derivs = []
        for order in range(5):
            c = np.polynomial.polynomial.polyder(coeffs, order) if order else coeffs
            value = np.polynomial.polynomial.polyval(tau, c) / self.duration**order
            derivs.append(value if order == 0 else np.where(inside, value, 0.0))
        start, delta = np.asarray(self.start), np.asarray(self.end) - np.asarray(self.start)
        vecs = [d[..., None] * delta for d in derivs]
        vecs[0] = vecs[0] + start
        zeros = np.zeros(t.shape)
        return FlatOutput(*vecs, np.full(t.shape, self.yaw), zeros, zeros.copy())


@dataclass(frozen=True)
class Circle:
    """Constant speed ``speed`` on a horizontal circle of radius ``radius`` around ``center``,
    starting at angle 0 (on +x of the centre) already moving; counter-clockwise seen from above.
    The centripetal acceleration is speed²/radius, so the tilt is atan(speed²/(radius·g)). It keeps
    circling after ``duration`` (there is no end state at rest to hold)."""

    center: tuple[float, float, float] = (0.0, 0.0, 1.0)
    radius: float = 2.0
    speed: float = 1.0
    duration: float = 12.566370614359172
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _vector3(self.center, "center")
        _positive(self.radius, "radius")
        _positive(self.speed, "speed")
        _positive(self.duration, "duration")

    def flat(self, t: float | np.ndarray) -> FlatOutput:
        t = np.asarray(t, dtype=float)
        w = self.speed / self.radius
        phase = w * t
        c, s = np.cos(phase), np.sin(phase)
        zeros = np.zeros(t.shape)
        r = self.radius

        def vec(x: np.ndarray, y: np.ndarray) -> np.ndarray:
            return np.stack([x, y, zeros], axis=-1)

        return FlatOutput(
            position=vec(r * c, r * s) + np.asarray(self.center),
            velocity=vec(-r * w * s, r * w * c),
            acceleration=vec(-r * w**2 * c, -r * w**2 * s),
            jerk=vec(r * w**3 * s, -r * w**3 * c),
            snap=vec(r * w**4 * c, r * w**4 * s),
            yaw=np.full(t.shape, self.yaw),
            yaw_rate=zeros,
            yaw_acceleration=zeros.copy(),
        )
