"""Geometric tracking control on SE(3) with flatness feed-forward, and the motor mixer.

Lee, Leok & McClamroch, "Geometric tracking control of a quadrotor UAV on SE(3)" (CDC 2010):

    a_cmd = sat(−k_x e_x − k_v e_v) + a_ref + g z_w,  f = m a_cmd · R z_b
    R_d   = rotation with z along a_cmd and heading ψ_ref
    e_R   = ½ vee(R_dᵀ R − Rᵀ R_d),                   e_Ω = Ω − Rᵀ R_d Ω_d
    M     = J(−k_R e_R − k_Ω e_Ω) + Ω × JΩ − J(Ω̂ Rᵀ R_d Ω_d − Rᵀ R_d Ω̇_d) − τ_gyro

where the desired body rates Ω_d and angular accelerations Ω̇_d are the flatness feed-forward of
the reference's jerk and snap (:mod:`uavnav.flight.flatness`), and τ_gyro, the rotors'
gyroscopic torque computed from the measured rotor speeds, is cancelled. Gains are normalised by
mass and inertia (units 1/s² and 1/s), so one set suits airframes of different size. The mixer
inverts the allocation matrix of :mod:`uavnav.flight.quadrotor` and saturates each rotor. The
feedback acceleration is capped in norm (sat), which keeps large errors from saturating rotors.

A disturbance observer (the default) or integral action on position, or both, hold a steady
disturbance (wind through drag, a heavier vehicle than the model).

The disturbance observer (``observer_bandwidth`` > 0, 10 rad/s by default) compares the
acceleration measured over the last control period, (v_k − v_{k−1})/dt, with the nominal model's
for the rotor speeds commanded then, (b ΣΩ²/m) R z_b − g z_w averaged over the attitudes at the
period's two ends, low-passes the difference d̂ at
that bandwidth (first order, exact at the control period) and subtracts it from a_cmd, clamped
per axis to ``max_integral_acceleration``. It is a filter, not an integrator of position, so a
large transient does not wind it up.

The integral (``integral`` > 0, off by default): a_cmd gains −k_i ∫e_x dt, advanced after each
command by the control period. Anti-windup, three ways: the integral stops while the
proportional-derivative feedback is at its cap; the error is clipped to ± ``integral_error_band``
per axis before it is integrated (a large transient, e.g. a start 0.4 m off the reference, winds
it up no faster than a steady offset of that size); and |k_i ∫e_x| is clamped per axis to
``max_integral_acceleration``.

With k_i = 0 and no observer the law is the one above, bit for bit. Gains and the measurements
behind them: :class:`ControllerGains` and docs/flight-disturbances.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.errors import ConfigError
from uavnav.flight.airframe import OS4, Airframe
from uavnav.flight.flatness import flat_to_state, rotation_from_thrust_and_yaw
from uavnav.flight.quadrotor import QuadState, gyroscopic_torque, rotation_matrix
from uavnav.trajectory.flat import FlatOutput

Vec3 = tuple[float, float, float]


#: Bandwidth of the disturbance observer by default (rad/s). Under the Goal condition of
#: docs/flight-disturbances.md it gave 5× less RMSE than the best-damped integral (k_i = 36) and
#: no gain from adding the integral to it; 10 rather than 20 rad/s (a little better still) keeps
#: it well below the 100 Hz control loop (Nyquist 314 rad/s), sensor noise and motor lag.
OBSERVER_BANDWIDTH = 10.0


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the SE(3) controller, per unit mass (position) and per unit inertia (attitude).

    Defaults are ours (assumed), chosen with the tracking bench on the Hummingbird and checked on
    the OS4: position loop ω_n = 6 rad/s, attitude loop ω_n = 30 rad/s, both critically damped
    (k_v = 2ω_n, k_x = ω_n²); stiffer attitude gains go unstable from a start at rest once the
    rotors saturate.
    """

    position: Vec3 = (36.0, 36.0, 36.0)
    """k_x (1/s²): acceleration commanded per metre of position error, per axis."""
    velocity: Vec3 = (12.0, 12.0, 12.0)
    """k_v (1/s): acceleration commanded per m/s of velocity error, per axis."""
    attitude: Vec3 = (900.0, 900.0, 150.0)
    """k_R (1/s²): angular acceleration per unit of attitude error (roll, pitch, yaw)."""
    rate: Vec3 = (60.0, 60.0, 25.0)
    """k_Ω (1/s): angular acceleration per rad/s of body-rate error (roll, pitch, yaw)."""
    integral: Vec3 = (0.0, 0.0, 0.0)
    """k_i (1/s³): acceleration commanded per metre·second of integrated position error, per axis;
    0 (the default: the observer does better, docs/flight-disturbances.md) turns it off. With
    k_v = 12, k_x = 36 the loop is stable for k_i < 432; 36 places its poles at −8.1 and
    −1.95 ± 0.81j."""
    max_integral_acceleration: float = 5.0
    """Clamp of |k_i ∫e_x| and of the observer's |d̂| per axis (m/s², about half a g: enough for a
    vehicle 50 % heavier than the model); assumed."""
    observer_bandwidth: float = OBSERVER_BANDWIDTH
    """L (rad/s): bandwidth of the disturbance observer; 0 = off. Chosen by measurement against
    the integral (docs/flight-disturbances.md)."""
    integral_error_band: float = 0.05
    """Anti-windup: the position error is clipped to ± this per axis before it is integrated
    (m), so a large transient (a start off the reference) winds the integral up no faster than a
    steady offset of this size would; assumed, from the perturbed-start test."""
    max_feedback_acceleration: float = 15.0
    """Cap on |k_x e_x + k_v e_v| (m/s², about 1.5 g): far from the reference (a start at rest, a
    gust) the feedback asks for a bounded tilt instead of saturating the rotors; assumed."""
    feedforward: bool = True
    """Feed the reference's body rates and angular accelerations forward (flatness)."""
    cancel_gyroscopic: bool = True
    """Cancel the rotors' gyroscopic torque computed from the measured rotor speeds."""

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "attitude", "rate"):
            value = getattr(self, name)
            if isinstance(value, jax.Array) or any(isinstance(v, jax.Array) for v in value):
                return  # rebuilt from traced leaves inside jit: already validated outside
            arr = np.asarray(value, dtype=float)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                raise ConfigError(f"gains.{name} must be 3 positive numbers, got {value!r}")
            object.__setattr__(self, name, tuple(float(v) for v in arr))
        if not (
            isinstance(self.integral, jax.Array)
            or any(isinstance(v, jax.Array) for v in self.integral)
        ):
            arr = np.asarray(self.integral, dtype=float)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise ConfigError(f"gains.integral must be 3 numbers ≥ 0, got {self.integral!r}")
            object.__setattr__(self, "integral", tuple(float(v) for v in arr))
        bandwidth = self.observer_bandwidth
        if isinstance(bandwidth, (int, float)) and not (np.isfinite(bandwidth) and bandwidth >= 0):
            raise ConfigError(
                f"gains.observer_bandwidth must be ≥ 0 rad/s (0 = off), got {bandwidth!r}"
            )
        for name, unit in (("max_integral_acceleration", "m/s²"), ("integral_error_band", "m")):
            value = getattr(self, name)
            if isinstance(value, (int, float)) and not (np.isfinite(value) and value > 0):
                raise ConfigError(f"gains.{name} must be a positive number ({unit}), got {value!r}")
        cap = self.max_feedback_acceleration
        if isinstance(cap, (int, float)) and not (np.isfinite(cap) and cap > 0):
            raise ConfigError(
                f"gains.max_feedback_acceleration must be a positive number (m/s²), got {cap!r}"
            )


jax.tree_util.register_dataclass(
    ControllerGains,
    data_fields=[
        "position",
        "velocity",
        "attitude",
        "rate",
        "integral",
        "max_integral_acceleration",
        "integral_error_band",
        "observer_bandwidth",
        "max_feedback_acceleration",
    ],
    meta_fields=["feedforward", "cancel_gyroscopic"],
)


class ControlCommand(NamedTuple):
    """What the controller asks of the vehicle at one instant."""

    rotor_speeds: jnp.ndarray
    """(4,) commanded rotor speeds Ω1..Ω4 after saturation (rad/s)."""
    thrust: jnp.ndarray
    """() total thrust wanted before saturation (N)."""
    moment: jnp.ndarray
    """(3,) body torque wanted before saturation (N·m)."""


def mix(thrust: jnp.ndarray, moment: jnp.ndarray, airframe: Airframe) -> jnp.ndarray:
    """Rotor speeds (rad/s) that produce ``thrust`` (N) and body ``moment`` (N·m): the closed-form
    inverse of :func:`~uavnav.flight.quadrotor.allocation_matrix`, each Ω² clipped to the
    rotor limits before the square root."""
    b, d, arm = airframe.thrust_factor, airframe.drag_factor, airframe.arm_length
    f = thrust / (4.0 * b)
    mx = moment[..., 0] / (2.0 * arm * b)
    my = moment[..., 1] / (2.0 * arm * b)
    mz = moment[..., 2] / (4.0 * d)
    squared = jnp.stack([f - my - mz, f - mx + mz, f + my - mz, f + mx + mz], axis=-1)
    squared = jnp.clip(squared, airframe.rotor_speed_min**2, airframe.rotor_speed_max**2)
    return jnp.sqrt(squared)


def _vee(m: jnp.ndarray) -> jnp.ndarray:
    return jnp.stack([m[2, 1], m[0, 2], m[1, 0]])


def _hat(v: jnp.ndarray) -> jnp.ndarray:
    zero = jnp.zeros_like(v[0])
    return jnp.stack(
        [
            jnp.stack([zero, -v[2], v[1]]),
            jnp.stack([v[2], zero, -v[0]]),
            jnp.stack([-v[1], v[0], zero]),
        ]
    )


def _pd_feedback(state: QuadState, flat: FlatOutput, gains: ControllerGains) -> jnp.ndarray:
    kx, kv = jnp.asarray(gains.position), jnp.asarray(gains.velocity)
    return -kx * (state.position - flat.position) - kv * (state.velocity - flat.velocity)


def integrate_position_error(
    integral: jnp.ndarray,
    state: QuadState,
    flat: FlatOutput,
    gains: ControllerGains,
    dt: float | jnp.ndarray,
) -> jnp.ndarray:
    """∫e_x dt (m·s, (3,)) after one more control period ``dt`` (s), with the anti-windup of the
    module docstring: frozen while the feedback is capped, |k_i ∫e_x| ≤ the clamp per axis."""
    capped = jnp.linalg.norm(_pd_feedback(state, flat, gains)) > gains.max_feedback_acceleration
    ki = jnp.asarray(gains.integral)
    limit = gains.max_integral_acceleration / jnp.maximum(ki, 1e-12)
    band = gains.integral_error_band
    error = jnp.clip(state.position - flat.position, -band, band)
    advanced = jnp.clip(integral + error * dt, -limit, limit)
    return jnp.where(capped, integral, advanced)


class ObserverState(NamedTuple):
    """What the disturbance observer carries from one control period to the next."""

    estimate: jnp.ndarray
    """(3,) d̂, the unmodelled acceleration (m/s², world frame)."""
    velocity: jnp.ndarray
    """(3,) velocity measured at the previous control instant (m/s)."""
    predicted: jnp.ndarray
    """(3,) the nominal model's acceleration at the start of the previous period (m/s²)."""
    command: jnp.ndarray
    """(4,) the rotor speeds commanded over the previous period (rad/s)."""


def nominal_acceleration(
    state: QuadState, rotor_speeds: jnp.ndarray, airframe: Airframe
) -> jnp.ndarray:
    """(b ΣΩ²/m) R z_b − g z_w for the attitude of ``state`` and ``rotor_speeds`` (m/s²)."""
    thrust = airframe.thrust_factor * jnp.sum(rotor_speeds**2)
    accel = rotation_matrix(state.attitude)[:, 2] * thrust / airframe.mass
    return accel.at[2].add(-airframe.gravity)


def observer_start(state: QuadState, airframe: Airframe, dt: float | jnp.ndarray) -> ObserverState:
    """No disturbance estimated yet: the period before the start is taken as flown exactly as
    the model says at the current rotor speeds, so the first update changes nothing."""
    predicted = nominal_acceleration(state, state.rotor_speeds, airframe)
    return ObserverState(
        jnp.zeros(3), state.velocity - predicted * dt, predicted, state.rotor_speeds
    )


def observe(
    observer: ObserverState,
    state: QuadState,
    airframe: Airframe,
    gains: ControllerGains,
    dt: float | jnp.ndarray,
) -> ObserverState:
    """d̂ updated with the period that just ended (module docstring): the model's acceleration
    over it is the mean of its values at the period's two ends (the attitude turns during it,
    the command is held); ``predicted`` is left for :func:`observer_predicts` to set."""
    alpha = 1.0 - jnp.exp(-gains.observer_bandwidth * dt)
    model = 0.5 * (observer.predicted + nominal_acceleration(state, observer.command, airframe))
    innovation = (state.velocity - observer.velocity) / dt - model - observer.estimate
    cap = gains.max_integral_acceleration
    estimate = jnp.clip(observer.estimate + alpha * innovation, -cap, cap)
    return observer._replace(estimate=estimate, velocity=state.velocity)


def observer_predicts(
    observer: ObserverState, state: QuadState, command: jnp.ndarray, airframe: Airframe
) -> ObserverState:
    """Store the nominal acceleration of the rotor-speed ``command`` just issued."""
    return observer._replace(
        predicted=nominal_acceleration(state, command, airframe), command=command
    )


def se3_command(
    state: QuadState,
    flat: FlatOutput,
    airframe: Airframe,
    gains: ControllerGains,
    integral: jnp.ndarray | None = None,
    disturbance_estimate: jnp.ndarray | None = None,
) -> ControlCommand:
    """One control update for a single state (unbatched) tracking one flat output; ``integral``
    is ∫e_x dt (m·s) of :func:`integrate_position_error` (None: no integral action),
    ``disturbance_estimate`` the observer's d̂ (m/s², None: no observer)."""
    g = airframe.gravity
    rot = rotation_matrix(state.attitude)
    feedback = _pd_feedback(state, flat, gains)
    norm = jnp.linalg.norm(feedback)
    cap = gains.max_feedback_acceleration
    feedback = feedback * jnp.minimum(1.0, cap / jnp.maximum(norm, 1e-12))
    a_cmd = feedback + flat.acceleration
    if integral is not None:
        a_cmd = a_cmd - jnp.asarray(gains.integral) * integral
    if disturbance_estimate is not None:
        a_cmd = a_cmd - disturbance_estimate
    a_cmd = a_cmd.at[2].add(g)
    thrust = airframe.mass * jnp.dot(a_cmd, rot[:, 2])
    rot_d = rotation_from_thrust_and_yaw(a_cmd, flat.yaw)

    inertia = jnp.stack([airframe.inertia_x, airframe.inertia_y, airframe.inertia_z])
    w = state.body_rates
    rel = rot.T @ rot_d
    e_r = 0.5 * _vee(rot_d.T @ rot - rel)
    if gains.feedforward:
        ff = flat_to_state(flat, airframe)
        w_d = rel @ ff.body_rates
        alpha_ff = _hat(w) @ w_d - rel @ ff.angular_acceleration
    else:
        w_d = jnp.zeros(3)
        alpha_ff = jnp.zeros(3)
    e_w = w - w_d
    k_r, k_w = jnp.asarray(gains.attitude), jnp.asarray(gains.rate)
    moment = inertia * (-k_r * e_r - k_w * e_w - alpha_ff) + jnp.cross(w, inertia * w)
    if gains.cancel_gyroscopic:
        moment = moment - gyroscopic_torque(w, state.rotor_speeds, airframe)
    return ControlCommand(mix(thrust, moment, airframe), thrust, moment)


class SE3Controller:
    """RotorPy's *controller* role over the pure :func:`se3_command`:
    ``update(t, state, flat) -> ControlCommand``, called once per control period ``dt`` (s); it
    keeps the position integral between calls (:meth:`reset` clears it)."""

    def __init__(
        self, airframe: Airframe = OS4, gains: ControllerGains | None = None, dt: float = 0.01
    ) -> None:
        self.airframe = airframe
        self.gains = gains or ControllerGains()
        self.dt = dt
        self._update = jax.jit(se3_command)
        self._integrate = jax.jit(integrate_position_error)
        self.reset()

    def reset(self) -> None:
        """Forget the integrated position error and the observer's estimate."""
        self.integral = np.zeros(3)
        self._observer: ObserverState | None = None

    def update(self, t: float, state: QuadState, flat: FlatOutput) -> ControlCommand:
        """Command for ``state`` at time ``t`` (s) tracking ``flat`` (the reference at ``t``)."""
        del t  # the law is time-invariant; the reference carries the time
        with jax.enable_x64(True):
            flat = FlatOutput(*(jnp.asarray(x, dtype=jnp.float64) for x in flat))
            state = QuadState(*(jnp.asarray(x, dtype=jnp.float64) for x in state))
            integral = jnp.asarray(self.integral, dtype=jnp.float64)
            observer = self._observer or observer_start(state, self.airframe, self.dt)
            observer = observe(observer, state, self.airframe, self.gains, self.dt)
            command = self._update(
                state, flat, self.airframe, self.gains, integral, observer.estimate
            )
            self._observer = observer_predicts(observer, state, command.rotor_speeds, self.airframe)
            self.integral = np.asarray(self._integrate(integral, state, flat, self.gains, self.dt))
            return ControlCommand(*(np.asarray(x) for x in command))
