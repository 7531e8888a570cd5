"""The quadrotor: its state record and the rigid-body model with rotors (the dynamics).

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
the airframe's limits. There is no ground contact.

Aerodynamic forces are RotorPy's (``rotorpy/vehicles/multirotor.py``, ``aero=True``) and act only
when the air's velocity (``wind``, world frame) is passed to :func:`step`; without it the model
is the paper's, drag-free. With v_a = Rᵀ(v − wind) the body airspeed and v_i = v_a + ω × r_i the
airspeed at rotor i (hub r_i):

    D   = −|v_a| diag(c_Dx, c_Dy, c_Dz) v_a          parasitic drag at the centre of mass
    H_i = −Ω_i diag(k_d, k_d, k_z) v_i                rotor drag and induced inflow at hub i
    T_i = b Ω_i² + k_h (v_i,x² + v_i,y²)              thrust with translational lift

and the hub forces add the torques r_i × (H_i + k_h(…) z_b). RotorPy's flapping moment has
k_flap = 0 for its airframes and is left out.

Every function here is pure and written in ``jax.numpy`` so that the closed loop can run inside
one ``lax.scan``; they also accept plain numpy inputs. The parameters they take are an
:class:`~uavnav.flight.airframe.Airframe`.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.flight.airframe import OS4, Airframe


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


def rotor_positions(airframe: Airframe) -> jnp.ndarray:
    """(4, 3) rotor hubs in the body frame ('+': front, right, back, left) (m)."""
    arm = jnp.asarray(airframe.arm_length, dtype=float)
    zero = jnp.zeros_like(arm)
    return jnp.stack(
        [
            jnp.stack([arm, zero, zero]),
            jnp.stack([zero, -arm, zero]),
            jnp.stack([-arm, zero, zero]),
            jnp.stack([zero, arm, zero]),
        ]
    )


def aerodynamic_wrench(
    body_airspeed: jnp.ndarray,
    body_rates: jnp.ndarray,
    rotor_speeds: jnp.ndarray,
    airframe: Airframe,
) -> tuple[jnp.ndarray, jnp.ndarray]:
    """RotorPy's drag and translational lift (module docstring) for one state: body force (3,)
    in N and body torque (3,) in N·m, from the body airspeed v_a (m/s) and body rates (rad/s)."""
    hubs = rotor_positions(airframe)
    local = body_airspeed[None, :] + jnp.cross(body_rates[None, :], hubs)  # (4, 3)
    c_d = jnp.stack(
        [airframe.parasitic_drag_x, airframe.parasitic_drag_y, airframe.parasitic_drag_z]
    )
    drag = -jnp.sqrt(jnp.sum(body_airspeed**2)) * c_d * body_airspeed
    k_rotor = jnp.stack([airframe.rotor_drag, airframe.rotor_drag, airframe.induced_inflow])
    hub = -rotor_speeds[:, None] * k_rotor[None, :] * local
    lift = airframe.translational_lift * (local[:, 0] ** 2 + local[:, 1] ** 2)
    hub = hub.at[:, 2].add(lift)
    return drag + jnp.sum(hub, axis=0), jnp.sum(jnp.cross(hubs, hub), axis=0)


def _derivative(
    body: _RigidBody,
    rotor_speeds: jnp.ndarray,
    airframe: Airframe,
    wind: jnp.ndarray | None = None,
) -> _RigidBody:
    thrust, torque = rotor_wrench(rotor_speeds, airframe)
    rot = rotation_matrix(body.attitude)
    accel = rot[..., :, 2] * (thrust / airframe.mass)[..., None]
    if wind is not None:
        airspeed = rot.T @ (body.velocity - wind)
        force, aero_torque = aerodynamic_wrench(airspeed, body.body_rates, rotor_speeds, airframe)
        accel = accel + rot @ force / airframe.mass
        torque = torque + aero_torque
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


def step(
    state: QuadState,
    command: jnp.ndarray,
    dt: float,
    airframe: Airframe,
    wind: jnp.ndarray | None = None,
) -> QuadState:
    """Advance ``dt`` seconds with rotor-speed ``command`` (rad/s, (4,)) held: classical RK4 on the
    rigid body, exact first-order lag on the rotors, quaternion re-normalised after the step.

    With ``wind`` (3,) (the air's velocity in the world frame, m/s, held over the step) the
    aerodynamic forces act (unbatched state only); without it the model is drag-free."""
    command = clip_rotor_speeds(command, airframe)
    omega0 = state.rotor_speeds
    omega_half = rotor_speeds_after(omega0, command, 0.5 * dt, airframe)
    omega_end = rotor_speeds_after(omega0, command, dt, airframe)
    # With τ_m = 0 the rotors switch to the command at the start of the step.
    omega_start = rotor_speeds_after(omega0, command, 0.0, airframe)
    body = _RigidBody(state.position, state.velocity, state.attitude, state.body_rates)

    def shifted(k: _RigidBody, h: float) -> _RigidBody:
        return jax.tree_util.tree_map(lambda y, dy: y + h * dy, body, k)

    k1 = _derivative(body, omega_start, airframe, wind)
    k2 = _derivative(shifted(k1, 0.5 * dt), omega_half, airframe, wind)
    k3 = _derivative(shifted(k2, 0.5 * dt), omega_half, airframe, wind)
    k4 = _derivative(shifted(k3, dt), omega_end, airframe, wind)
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

    def step(
        self,
        state: QuadState,
        command: np.ndarray,
        dt: float,
        wind: np.ndarray | None = None,
    ) -> QuadState:
        """Advance ``dt`` seconds holding the rotor-speed command (rad/s), in float64; with
        ``wind`` (air velocity, world frame, m/s) the aerodynamic forces act."""
        with jax.enable_x64(True):
            state = QuadState(*(jnp.asarray(x, dtype=jnp.float64) for x in state))
            air = None if wind is None else jnp.asarray(wind, dtype=jnp.float64)
            command = jnp.asarray(command, dtype=jnp.float64)
            new = self._step(state, command, dt, self.airframe, air)
            return QuadState(*(np.asarray(x) for x in new))
