"""The quadrotor: airframe parameters, state record and the rigid-body model with rotors.

Conventions, stated once for the whole ``flight`` package:

- World frame: x along grid rows, y along grid columns, z up (metres); gravity is −g·z.
- Body frame: x forward, y left, z up (along the thrust).
- Attitude quaternion: **scalar-last (x, y, z, w)**, like scipy and RotorPy; it rotates body
  vectors into the world frame.
- '+' configuration, rotors numbered clockwise seen from above: 1 front (+x), 2 right (−y),
  3 back (−x), 4 left (+y). Rotors 1 and 3 spin counter-clockwise seen from above (spin vector
  +z), rotors 2 and 4 clockwise (spin vector −z).

The model is the one of the paper (after Bouabdallah's OS4 thesis): rotor speeds Ω_i give

    U1 = b (Ω1² + Ω2² + Ω3² + Ω4²)          total thrust along body z (N)
    U2 = l b (Ω4² − Ω2²)                     roll torque about body x (N·m)
    U3 = l b (Ω3² − Ω1²)                     pitch torque about body y (N·m)
    U4 = d (Ω2² + Ω4² − Ω1² − Ω3²)           yaw torque about body z (N·m)

and the rotors' angular momentum Jr·Ω_r·z_body, with Ω_r = Ω1 − Ω2 + Ω3 − Ω4, adds the
gyroscopic torque −ω × (Jr Ω_r z) = (−Jr Ω_r q, +Jr Ω_r p, 0). The yaw reaction of rotor
*acceleration* (Jr·dΩ_r/dt) is neglected, as in the paper. Rotor speeds follow their command
with an optional first-order lag (time constant τ_m), integrated exactly, and are saturated to
the airframe's limits. There is no ground contact and no aerodynamic drag.

Every function here is pure and written in ``jax.numpy`` so that the closed loop can run inside
one ``lax.scan``; they also accept plain numpy inputs.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.errors import ConfigError


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating))


@dataclass(frozen=True)
class Airframe:
    """Physical parameters of a '+' quadrotor, in SI units. Defaults: the OS4 of Bouabdallah.

    Source of the defaults: S. Bouabdallah, "Design and control of quadrotors with application to
    autonomous flying", EPFL thesis 3727 (2007), OS4 parameter table, as used by the paper.
    """

    name: str = "os4"
    """Label used in configs and reports."""
    mass: float = 0.65
    """m (kg)."""
    arm_length: float = 0.23
    """l, rotor hub to centre of mass (m)."""
    inertia_x: float = 7.5e-3
    """Ix, roll moment of inertia (kg·m²)."""
    inertia_y: float = 7.5e-3
    """Iy, pitch moment of inertia (kg·m²)."""
    inertia_z: float = 1.3e-2
    """Iz, yaw moment of inertia (kg·m²)."""
    rotor_inertia: float = 6e-5
    """Jr, inertia of one rotor about its axis (kg·m²); drives the gyroscopic term."""
    thrust_factor: float = 3.13e-5
    """b, thrust of one rotor per squared speed (N·s²)."""
    drag_factor: float = 7.5e-7
    """d, reaction torque of one rotor per squared speed (N·m·s²)."""
    rotor_speed_min: float = 0.0
    """Lowest rotor speed (rad/s); assumed (the rotors may stop)."""
    rotor_speed_max: float = 450.0
    """Highest rotor speed (rad/s); assumed: about twice the hover speed (≈ 226 rad/s), i.e. a
    thrust-to-weight ratio near 4."""
    motor_time_constant: float = 0.0
    """τ_m, first-order lag of a rotor behind its command (s); 0 = instantaneous, as the paper's
    model treats rotor speeds as inputs (assumed)."""
    gravity: float = 9.81
    """g (m/s²)."""

    def __post_init__(self) -> None:
        if not all(_is_number(getattr(self, f.name)) for f in dataclasses.fields(self)[1:]):
            return  # rebuilt from traced leaves inside jit: already validated outside
        positive = (
            "mass",
            "arm_length",
            "inertia_x",
            "inertia_y",
            "inertia_z",
            "thrust_factor",
            "drag_factor",
            "rotor_speed_max",
            "gravity",
        )
        for name in positive:
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ConfigError(f"airframe.{name} must be a positive number, got {value!r}")
        for name in ("rotor_inertia", "rotor_speed_min", "motor_time_constant"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ConfigError(f"airframe.{name} must be ≥ 0, got {value!r}")
        if self.rotor_speed_min >= self.rotor_speed_max:
            raise ConfigError(
                f"airframe.rotor_speed_min ({self.rotor_speed_min}) must be below "
                f"rotor_speed_max ({self.rotor_speed_max})"
            )
        if self.max_thrust <= self.mass * self.gravity:
            raise ConfigError(
                f"airframe {self.name!r} cannot hover: 4·b·Ω_max² = {self.max_thrust:.3g} N is "
                f"not above m·g = {self.mass * self.gravity:.3g} N"
            )

    @property
    def inertia(self) -> np.ndarray:
        """Diagonal of the body inertia (Ix, Iy, Iz) (kg·m²)."""
        return np.array([self.inertia_x, self.inertia_y, self.inertia_z])

    @property
    def max_thrust(self) -> float:
        """4·b·Ω_max² (N)."""
        return 4.0 * self.thrust_factor * self.rotor_speed_max**2

    @property
    def hover_rotor_speed(self) -> float:
        """Speed of each rotor at hover, sqrt(m·g / (4·b)) (rad/s)."""
        return float(np.sqrt(self.mass * self.gravity / (4.0 * self.thrust_factor)))


jax.tree_util.register_dataclass(
    Airframe,
    data_fields=[f.name for f in dataclasses.fields(Airframe) if f.name != "name"],
    meta_fields=["name"],
)

#: RotorPy's AscTec Hummingbird (rotorpy/vehicles/hummingbird_params.py, RotorPy 3.0.0), mapped
#: onto this model: k_eta → thrust factor b, k_m → drag factor d, its hub distance 0.17 m → arm
#: length l (RotorPy mounts the rotors in an 'x'; here they sit on the body axes, so roll/pitch
#: torque per rotor-thrust difference is l instead of l/√2), tau_m → motor time constant. RotorPy
#: models no rotor inertia, so Jr = 0; aerodynamic drag (c_D, k_d, k_z) is not modelled.
HUMMINGBIRD = Airframe(
    name="hummingbird",
    mass=0.500,
    arm_length=0.17,
    inertia_x=3.65e-3,
    inertia_y=3.68e-3,
    inertia_z=7.03e-3,
    rotor_inertia=0.0,
    thrust_factor=5.57e-6,
    drag_factor=1.36e-7,
    rotor_speed_min=0.0,
    rotor_speed_max=1500.0,
    motor_time_constant=0.005,
    gravity=9.81,
)

OS4 = Airframe()

AIRFRAMES: dict[str, Airframe] = {"os4": OS4, "hummingbird": HUMMINGBIRD}


def airframe_by_name(name: str) -> Airframe:
    """One of the presets in :data:`AIRFRAMES`; an unknown name lists the known ones."""
    if name not in AIRFRAMES:
        raise ConfigError(f"airframe {name!r} is unknown; known airframes: {sorted(AIRFRAMES)}")
    return AIRFRAMES[name]


class QuadState(NamedTuple):
    """State of the quadrotor; arrays may carry leading batch/time axes."""

    position: jnp.ndarray
    """(..., 3) m, world frame."""
    velocity: jnp.ndarray
    """(..., 3) m/s, world frame."""
    attitude: jnp.ndarray
    """(..., 4) unit quaternion, scalar-last (x, y, z, w), body → world."""
    body_rates: jnp.ndarray
    """(..., 3) angular velocity in the body frame (p, q, r) (rad/s)."""
    rotor_speeds: jnp.ndarray
    """(..., 4) actual rotor speeds Ω1..Ω4 (rad/s)."""


def hover_state(
    airframe: Airframe, position: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> QuadState:
    """At rest, level, at ``position``, rotors spinning at the hover speed."""
    return QuadState(
        position=np.asarray(position, dtype=float).copy(),
        velocity=np.zeros(3),
        attitude=np.array([0.0, 0.0, 0.0, 1.0]),
        body_rates=np.zeros(3),
        rotor_speeds=np.full(4, airframe.hover_rotor_speed),
    )


def rotation_matrix(quaternion: jnp.ndarray) -> jnp.ndarray:
    """(..., 4) scalar-last unit quaternion → (..., 3, 3) rotation matrix body → world."""
    x, y, z, w = (quaternion[..., i] for i in range(4))
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    return jnp.stack([jnp.stack(row, axis=-1) for row in rows], axis=-2)


def quaternion_from_matrix(matrix: jnp.ndarray) -> jnp.ndarray:
    """(3, 3) rotation matrix → scalar-last quaternion with w ≥ 0 (Shepperd's method, no branch
    on traced values: the best-conditioned of the four candidates is picked with ``where``)."""
    m = matrix
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    candidates = jnp.stack(
        [
            jnp.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1], 1 + trace]),
            jnp.array(
                [
                    1 + m[0, 0] - m[1, 1] - m[2, 2],
                    m[0, 1] + m[1, 0],
                    m[0, 2] + m[2, 0],
                    m[2, 1] - m[1, 2],
                ]
            ),
            jnp.array(
                [
                    m[0, 1] + m[1, 0],
                    1 + m[1, 1] - m[0, 0] - m[2, 2],
                    m[1, 2] + m[2, 1],
                    m[0, 2] - m[2, 0],
                ]
            ),
            jnp.array(
                [
                    m[0, 2] + m[2, 0],
                    m[1, 2] + m[2, 1],
                    1 + m[2, 2] - m[0, 0] - m[1, 1],
                    m[1, 0] - m[0, 1],
                ]
            ),
        ]
    )
    best = jnp.argmax(jnp.array([trace, m[0, 0], m[1, 1], m[2, 2]]))
    q = candidates[best]
    q = q / jnp.linalg.norm(q)
    return jnp.where(q[3] < 0, -q, q)


def allocation_matrix(airframe: Airframe) -> jnp.ndarray:
    """A with (U1, U2, U3, U4) = A · (Ω1², Ω2², Ω3², Ω4²): thrust (N) and body torques (N·m)."""
    b, d, lb = (
        airframe.thrust_factor,
        airframe.drag_factor,
        airframe.arm_length * airframe.thrust_factor,
    )
    zero = jnp.zeros_like(jnp.asarray(b, dtype=float))
    return jnp.stack(
        [
            jnp.stack([b + zero, b + zero, b + zero, b + zero]),
            jnp.stack([zero, -lb + zero, zero, lb + zero]),
            jnp.stack([-lb + zero, zero, lb + zero, zero]),
            jnp.stack([-d + zero, d + zero, -d + zero, d + zero]),
        ]
    )


def rotor_wrench(rotor_speeds: jnp.ndarray, airframe: Airframe) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Rotor speeds (..., 4) → total thrust (...) in N and body torque (..., 3) in N·m."""
    u = jnp.einsum("ij,...j->...i", allocation_matrix(airframe), rotor_speeds**2)
    return u[..., 0], u[..., 1:]


def gyroscopic_torque(
    body_rates: jnp.ndarray, rotor_speeds: jnp.ndarray, airframe: Airframe
) -> jnp.ndarray:
    """−ω × (Jr Ω_r z_body) with Ω_r = Ω1 − Ω2 + Ω3 − Ω4: (−Jr Ω_r q, +Jr Ω_r p, 0) (N·m)."""
    omega_r = (
        rotor_speeds[..., 0] - rotor_speeds[..., 1] + rotor_speeds[..., 2] - rotor_speeds[..., 3]
    )
    h = airframe.rotor_inertia * omega_r
    p, q = body_rates[..., 0], body_rates[..., 1]
    return jnp.stack([-h * q, h * p, jnp.zeros_like(h)], axis=-1)


class _RigidBody(NamedTuple):
    position: jnp.ndarray
    velocity: jnp.ndarray
    attitude: jnp.ndarray
    body_rates: jnp.ndarray


def _derivative(body: _RigidBody, rotor_speeds: jnp.ndarray, airframe: Airframe) -> _RigidBody:
    thrust, torque = rotor_wrench(rotor_speeds, airframe)
    rot = rotation_matrix(body.attitude)
    accel = rot[..., :, 2] * (thrust / airframe.mass)[..., None]
    accel = accel.at[..., 2].add(-airframe.gravity)
    w = body.body_rates
    qv, qw = body.attitude[..., :3], body.attitude[..., 3:]
    q_dot = jnp.concatenate(
        [0.5 * (qw * w + jnp.cross(qv, w)), -0.5 * jnp.sum(qv * w, axis=-1, keepdims=True)],
        axis=-1,
    )
    inertia = jnp.stack([airframe.inertia_x, airframe.inertia_y, airframe.inertia_z])
    w_dot = (
        torque - jnp.cross(w, inertia * w) + gyroscopic_torque(w, rotor_speeds, airframe)
    ) / inertia
    return _RigidBody(body.velocity, accel, q_dot, w_dot)


def clip_rotor_speeds(rotor_speeds: jnp.ndarray, airframe: Airframe) -> jnp.ndarray:
    """Saturate rotor speeds to [Ω_min, Ω_max]."""
    return jnp.clip(rotor_speeds, airframe.rotor_speed_min, airframe.rotor_speed_max)


def rotor_speeds_after(
    rotor_speeds: jnp.ndarray, command: jnp.ndarray, elapsed: float, airframe: Airframe
) -> jnp.ndarray:
    """Exact first-order response of the rotors to a held (saturated) command after ``elapsed``
    seconds; with τ_m = 0 the rotors are at the command at once."""
    tau = airframe.motor_time_constant
    decay = jnp.where(tau > 0, jnp.exp(-elapsed / jnp.maximum(tau, 1e-12)), 0.0)
    return command + (rotor_speeds - command) * decay


def step(state: QuadState, command: jnp.ndarray, dt: float, airframe: Airframe) -> QuadState:
    """Advance ``dt`` seconds with rotor-speed ``command`` (rad/s, (4,)) held: classical RK4 on the
    rigid body, exact first-order lag on the rotors, quaternion re-normalised after the step."""
    command = clip_rotor_speeds(command, airframe)
    omega0 = state.rotor_speeds
    omega_half = rotor_speeds_after(omega0, command, 0.5 * dt, airframe)
    omega_end = rotor_speeds_after(omega0, command, dt, airframe)
    # With τ_m = 0 the rotors switch to the command at the start of the step.
    omega_start = rotor_speeds_after(omega0, command, 0.0, airframe)
    body = _RigidBody(state.position, state.velocity, state.attitude, state.body_rates)

    def shifted(k: _RigidBody, h: float) -> _RigidBody:
        return jax.tree_util.tree_map(lambda y, dy: y + h * dy, body, k)

    k1 = _derivative(body, omega_start, airframe)
    k2 = _derivative(shifted(k1, 0.5 * dt), omega_half, airframe)
    k3 = _derivative(shifted(k2, 0.5 * dt), omega_half, airframe)
    k4 = _derivative(shifted(k3, dt), omega_end, airframe)
    new = jax.tree_util.tree_map(
        lambda y, a, b, c, d: y + dt / 6.0 * (a + 2.0 * b + 2.0 * c + d), body, k1, k2, k3, k4
    )
    attitude = new.attitude / jnp.linalg.norm(new.attitude, axis=-1, keepdims=True)
    return QuadState(new.position, new.velocity, attitude, new.body_rates, omega_end)


class Quadrotor:
    """RotorPy's *vehicle* role over the pure :func:`step`: ``step(state, command, dt)``."""

    def __init__(self, airframe: Airframe = OS4) -> None:
        self.airframe = airframe
        self._step = jax.jit(step)

    def step(self, state: QuadState, command: np.ndarray, dt: float) -> QuadState:
        """Advance ``dt`` seconds holding the rotor-speed command (rad/s), in float64."""
        with jax.enable_x64(True):
            state = QuadState(*(jnp.asarray(x, dtype=jnp.float64) for x in state))
            new = self._step(state, jnp.asarray(command, dtype=jnp.float64), dt, self.airframe)
            return QuadState(*(np.asarray(x) for x in new))
