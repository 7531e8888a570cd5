"""Differential flatness: thrust, attitude, body rates and angular accelerations from flat outputs.

After Mellinger & Kumar, "Minimum snap trajectory generation and control for quadrotors" (ICRA
2011). With u = T/m the mass-normalised thrust and t = a + g·z_w = u·z_b:

- z_b = t/|t|, x_c = (cos ψ, sin ψ, 0), y_b = z_b × x_c / |z_b × x_c|, x_b = y_b × z_b;
- jerk j = u̇ z_b + u (q x_b − p y_b) gives u̇ = z_b·j, p = −y_b·j/u, q = x_b·j/u;
- the yaw constraint y_b·x_c = 0 differentiated once gives r exactly (not the small-angle
  r ≈ ψ̇ z_w·z_b), and twice gives the yaw angular acceleration;
- snap s = ü z_b + 2u̇ ω×z_b + u(α×z_b + ω×(ω×z_b)) gives the roll/pitch angular accelerations.

The functions broadcast over leading axes, so one call evaluates a whole sampled reference.
The formulas are singular where the thrust vanishes (free fall) or the body x axis is
perpendicular to the yaw heading (90° pitch).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.errors import ConfigError, TrajectoryError
from uavnav.flight.airframe import Airframe
from uavnav.flight.quadrotor import allocation_matrix
from uavnav.trajectory.flat import FlatOutput, Reference


class FlatState(NamedTuple):
    """Thrust and attitude that realise a flat output (with the flat output's leading axes)."""

    thrust: jnp.ndarray
    """(...) total thrust T = m·|a + g z| (N)."""
    rotation: jnp.ndarray
    """(..., 3, 3) body → world rotation whose columns are x_b, y_b, z_b."""
    body_rates: jnp.ndarray
    """(..., 3) angular velocity in the body frame (p, q, r) (rad/s)."""
    angular_acceleration: jnp.ndarray
    """(..., 3) angular acceleration in the body frame (rad/s²)."""


def _dot(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    return jnp.sum(a * b, axis=-1)


def _unit(v: jnp.ndarray) -> jnp.ndarray:
    return v / jnp.linalg.norm(v, axis=-1, keepdims=True)


def rotation_from_thrust_and_yaw(thrust_vector: jnp.ndarray, yaw: jnp.ndarray) -> jnp.ndarray:
    """The rotation whose z axis is along ``thrust_vector`` (..., 3) and whose x axis points as
    close as possible to the heading ``yaw`` (...) (rad)."""
    zb = _unit(thrust_vector)
    xc = jnp.stack([jnp.cos(yaw), jnp.sin(yaw), jnp.zeros_like(yaw)], axis=-1)
    yb = _unit(jnp.cross(zb, xc))
    xb = jnp.cross(yb, zb)
    return jnp.stack([xb, yb, zb], axis=-1)


@jax.jit
def flat_to_state(flat: FlatOutput, airframe: Airframe) -> FlatState:
    """Thrust, rotation, body rates and angular accelerations along the flat output (compiled
    once per input shape)."""
    g = airframe.gravity
    acc = jnp.asarray(flat.acceleration)
    jerk = jnp.asarray(flat.jerk)
    snap = jnp.asarray(flat.snap)
    yaw = jnp.asarray(flat.yaw)
    yaw_rate = jnp.asarray(flat.yaw_rate)
    yaw_acc = jnp.asarray(flat.yaw_acceleration)

    t_vec = acc.at[..., 2].add(g)
    u = jnp.linalg.norm(t_vec, axis=-1)
    rot = rotation_from_thrust_and_yaw(t_vec, yaw)
    xb, yb, zb = rot[..., :, 0], rot[..., :, 1], rot[..., :, 2]
    zeros = jnp.zeros_like(yaw)
    xc = jnp.stack([jnp.cos(yaw), jnp.sin(yaw), zeros], axis=-1)
    yc = jnp.stack([-jnp.sin(yaw), jnp.cos(yaw), zeros], axis=-1)

    u_dot = _dot(zb, jerk)
    p = -_dot(yb, jerk) / u
    q = _dot(xb, jerk) / u
    xb_xc = _dot(xb, xc)
    r = (p * _dot(zb, xc) + yaw_rate * _dot(yb, yc)) / xb_xc

    # The z_b component of snap is ü, which does not enter the angular accelerations.
    alpha1 = (-_dot(yb, snap) - 2.0 * u_dot * p) / u + r * q
    alpha2 = (_dot(xb, snap) - 2.0 * u_dot * q) / u - r * p
    omega_w = p[..., None] * xb + q[..., None] * yb + r[..., None] * zb
    alpha3 = (
        alpha1 * _dot(zb, xc)
        + q * _dot(omega_w, xc)
        + 2.0 * yaw_rate * (p * _dot(zb, yc) - r * _dot(xb, yc))
        + yaw_acc * _dot(yb, yc)
    ) / xb_xc
    return FlatState(
        thrust=airframe.mass * u,
        rotation=rot,
        body_rates=jnp.stack([p, q, r], axis=-1),
        angular_acceleration=jnp.stack([alpha1, alpha2, alpha3], axis=-1),
    )


@dataclass(frozen=True)
class FlightLimits:
    """Bounds a reference must respect to be flyable by an airframe."""

    max_tilt_deg: float = 35.0
    """Largest angle between body z and world z (degrees); assumed."""
    max_body_rate: float = 6.0
    """Largest body angular speed |ω| (rad/s); assumed."""
    thrust_margin: float = 0.8
    """Fraction of the airframe's maximum thrust 4·b·Ω_max² a reference may use, leaving the rest
    to the feedback, and of each rotor's b·Ω_max² (assumed)."""
    samples_per_second: float = 200.0
    """Sampling rate of the reference when checking it (Hz)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.max_tilt_deg < 90.0:
            raise ConfigError(f"limits.max_tilt_deg must be in (0, 90), got {self.max_tilt_deg}")
        if not self.max_body_rate > 0.0:
            raise ConfigError(f"limits.max_body_rate must be > 0 rad/s, got {self.max_body_rate}")
        if not 0.0 < self.thrust_margin <= 1.0:
            raise ConfigError(f"limits.thrust_margin must be in (0, 1], got {self.thrust_margin}")
        if not self.samples_per_second > 0.0:
            raise ConfigError(
                f"limits.samples_per_second must be > 0 Hz, got {self.samples_per_second}"
            )


class FeasibilityReport(NamedTuple):
    """Peaks of a reference against the limits; ``active_limit`` is the bound closest to (or most
    beyond) its limit, measured as peak/limit."""

    feasible: bool
    """True when every peak is within its limit."""
    peak_thrust_n: float
    """Largest thrust along the reference (N)."""
    thrust_limit_n: float
    """thrust_margin · 4·b·Ω_max² (N)."""
    peak_tilt_deg: float
    """Largest tilt (degrees)."""
    tilt_limit_deg: float
    peak_body_rate: float
    """Largest |ω| (rad/s)."""
    body_rate_limit: float
    active_limit: str
    """'thrust', 'tilt', 'body_rate' or 'rotor'."""
    ratio: float
    """peak/limit of the active bound (≤ 1 when feasible)."""
    peak_rotor_thrust_fraction: float = 0.0
    """Largest thrust of one rotor as a fraction of its b·Ω_max² (the 'rotor' bound's limit is
    thrust_margin); rotor forces from the flat thrust and torque J α + ω × Jω through the
    allocation matrix (the rotors' gyroscopic torque left out)."""
    peak_rotor: int = 0
    """Which rotor (1–4) reaches that peak."""
    peak_time_s: float = 0.0
    """Time of the active bound's peak along the reference (s)."""
    peak_segment: int | None = None
    """Segment (0-based) holding that time, when the reference has segments."""

    def __bool__(self) -> bool:  # lets a report be used directly as a check's answer
        return self.feasible


def sample_times(duration: float, rate_hz: float) -> np.ndarray:
    """Times from 0 to ``duration`` inclusive, at least ``rate_hz`` samples per second."""
    n = max(2, int(np.ceil(duration * rate_hz)) + 1)
    return np.linspace(0.0, duration, n)


def feasibility(
    reference: Reference, airframe: Airframe, limits: FlightLimits | None = None
) -> FeasibilityReport:
    """Sample ``reference`` and compare its peak thrust, tilt and body rate with ``limits``."""
    limits = limits or FlightLimits()
    times = sample_times(float(reference.duration), limits.samples_per_second)
    # Pad to a power of two (repeating the end) so that references of similar length, as the
    # stretching search tries them, reuse one compiled evaluation.
    padded = max(256, 1 << (len(times) - 1).bit_length())
    times = np.concatenate([times, np.full(padded - len(times), times[-1])])
    with jax.enable_x64(True):
        flat = reference.flat(times)
        fs = flat_to_state(FlatOutput(*(jnp.asarray(x) for x in flat)), airframe)
        thrust = np.asarray(fs.thrust)
        cos_tilt = np.clip(np.asarray(fs.rotation[..., 2, 2]), -1.0, 1.0)
        rates = np.linalg.norm(np.asarray(fs.body_rates), axis=-1)
        rotor = np.asarray(rotor_thrust_fractions(fs, airframe))
    series = {
        "thrust": thrust,
        "tilt": np.degrees(np.arccos(cos_tilt)),
        "body_rate": rates,
        "rotor": np.max(rotor, axis=-1),
    }
    peaks = {
        "thrust": (float(np.max(thrust)), limits.thrust_margin * airframe.max_thrust),
        "tilt": (float(np.max(series["tilt"])), limits.max_tilt_deg),
        "body_rate": (float(np.max(rates)), limits.max_body_rate),
        "rotor": (float(np.max(rotor)), limits.thrust_margin),
    }
    if not all(np.isfinite(peak) for peak, _ in peaks.values()):
        raise TrajectoryError(
            "the reference has a non-finite thrust, tilt or body rate (does it ask for free fall?)"
        )
    ratios = {name: peak / limit for name, (peak, limit) in peaks.items()}
    active = max(ratios, key=ratios.__getitem__)
    at = float(times[int(np.argmax(series[active]))])
    breakpoints = getattr(getattr(reference, "position", None), "breakpoints", None)
    segment = None
    if breakpoints is not None:
        inner = np.asarray(breakpoints, dtype=float)[1:-1]
        segment = int(np.searchsorted(inner, at, side="right"))
    return FeasibilityReport(
        feasible=bool(ratios[active] <= 1.0),
        peak_thrust_n=peaks["thrust"][0],
        thrust_limit_n=peaks["thrust"][1],
        peak_tilt_deg=peaks["tilt"][0],
        tilt_limit_deg=peaks["tilt"][1],
        peak_body_rate=peaks["body_rate"][0],
        body_rate_limit=peaks["body_rate"][1],
        active_limit=active,
        ratio=float(ratios[active]),
        peak_rotor_thrust_fraction=peaks["rotor"][0],
        peak_rotor=int(np.unravel_index(np.argmax(rotor), rotor.shape)[-1]) + 1,
        peak_time_s=at,
        peak_segment=segment,
    )


def rotor_thrust_fractions(fs: FlatState, airframe: Airframe) -> jnp.ndarray:
    """(..., 4) thrust b·Ω_i² of each rotor over its b·Ω_max², for the flat state ``fs``: the
    allocation matrix inverted for the thrust and the torque J α + ω × Jω; a negative value
    asks a rotor to push down."""
    inertia = jnp.stack([airframe.inertia_x, airframe.inertia_y, airframe.inertia_z])
    w = fs.body_rates
    moment = inertia * fs.angular_acceleration + jnp.cross(w, inertia * w)
    wrench = jnp.concatenate([fs.thrust[..., None], moment], axis=-1)
    squared = jnp.einsum("ij,...j->...i", jnp.linalg.inv(allocation_matrix(airframe)), wrench)
    return squared / airframe.rotor_speed_max**2
