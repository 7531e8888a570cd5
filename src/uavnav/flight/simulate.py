"""Closed-loop flight: the SE(3) controller and the quadrotor model stepped together in one
``lax.scan``, and the metrics of a flight.

The reference is evaluated once, vectorised, at every control instant; the scan then runs the
controller (zero-order hold of its rotor-speed command over a control period) and the RK4 model
(``substeps`` integration steps per control period) in float64. The scan runs over fixed-size
chunks of control steps, carrying the state from chunk to chunk, so flights of any length reuse
one compiled loop.

With a :class:`~uavnav.flight.disturbance.DisturbanceConfig` the flown vehicle may differ from the
controller's model (mass, inertia, motor lag), the air moves (steady wind + gusts, through drag)
and the controller sees noisy position and velocity; the seeded wind and noise sequences are drawn
before the scan and held over each control period. :func:`simulate_trials` flies several seeds at
once (``vmap`` over the sequences).
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.errors import ConfigError, TrajectoryError
from uavnav.flight.airframe import OS4, Airframe
from uavnav.flight.controller import (
    ControllerGains,
    ObserverState,
    integrate_position_error,
    mix,
    observe,
    observer_predicts,
    observer_start,
    se3_command,
)
from uavnav.flight.disturbance import (
    DisturbanceConfig,
    DisturbanceSequence,
    draw_sequence,
    flown_airframe,
)
from uavnav.flight.flatness import flat_to_state
from uavnav.flight.quadrotor import QuadState, quaternion_from_matrix, step
from uavnav.trajectory.flat import FlatOutput, Reference

#: Longest flight accepted, in control steps (10 hours at 100 Hz).
MAX_STEPS = 3_600_000


class FlightResult(NamedTuple):
    """A simulated flight, sampled at every control instant t_k = k·dt."""

    times: np.ndarray
    """(N+1,) s."""
    reference: np.ndarray
    """(N+1, 3) reference position at each time (m)."""
    states: QuadState
    """Flown states, each field with a leading (N+1,) time axis (state k is at times[k])."""
    commands: np.ndarray
    """(N, 4) rotor speeds commanded over [t_k, t_k+1) (rad/s)."""
    airframe: Airframe
    """The controller's model of the airframe."""
    vehicle: Airframe | None = None
    """The airframe that flew when it differs from the model (a disturbed flight), else None."""
    wind: np.ndarray | None = None
    """(N, 3) velocity of the air over [t_k, t_k+1) (m/s) when drag was on, else None."""


def _flat_at(reference: Reference, times: np.ndarray) -> FlatOutput:
    flat = reference.flat(times)
    out = FlatOutput(*(np.asarray(x, dtype=float) for x in flat))
    n = times.shape[0]
    for name, value in zip(FlatOutput._fields, out, strict=True):
        expected = (n, 3) if value.ndim == 2 else (n,)
        if value.shape != expected:
            raise TrajectoryError(
                f"reference.flat(t) returned {name} of shape {value.shape} for {n} times; "
                f"expected {expected}"
            )
        if not np.all(np.isfinite(value)):
            raise TrajectoryError(f"reference.flat(t) returned non-finite {name}")
    return out


def reference_state(reference: Reference, airframe: Airframe, t: float = 0.0) -> QuadState:
    """The state exactly on the reference at time ``t``: position, velocity, the flatness
    attitude and body rates, and the rotor speeds that produce its thrust and torque."""
    with jax.enable_x64(True):
        flat = _flat_at(reference, np.array([t]))
        flat = FlatOutput(*(jnp.asarray(x[0]) for x in flat))
        fs = flat_to_state(flat, airframe)
        inertia = jnp.asarray(airframe.inertia)
        w = fs.body_rates
        moment = inertia * fs.angular_acceleration + jnp.cross(w, inertia * w)
        state = QuadState(
            position=flat.position,
            velocity=flat.velocity,
            attitude=quaternion_from_matrix(fs.rotation),
            body_rates=w,
            rotor_speeds=mix(fs.thrust, moment, airframe),
        )
        return QuadState(*(np.asarray(x) for x in state))


class _Carry(NamedTuple):
    vehicle: QuadState
    integral: jnp.ndarray
    """∫e_x dt of the controller (m·s)."""
    observer: ObserverState
    """The controller's disturbance observer."""


@partial(jax.jit, static_argnames=("substeps", "aero", "batched"))
def _fly(
    initial: _Carry,
    flats: FlatOutput,
    model: Airframe,
    vehicle: Airframe,
    gains: ControllerGains,
    dt: jnp.ndarray,
    disturbances: DisturbanceSequence,
    substeps: int,
    aero: bool,
    batched: bool,
) -> tuple[_Carry, tuple[QuadState, jnp.ndarray]]:
    """One chunk of control periods; ``batched``: one flight per leading row of ``initial``
    and ``disturbances`` (the trials of :func:`simulate_trials`), all on the same reference."""
    h = dt / substeps

    def control_period(carry: _Carry, inputs: tuple) -> tuple[_Carry, tuple]:
        flat, seen = inputs
        state = carry.vehicle
        measured = state._replace(
            position=state.position + seen.position_noise,
            velocity=state.velocity + seen.velocity_noise,
        )
        observer = observe(carry.observer, measured, model, gains, dt)
        command = se3_command(
            measured, flat, model, gains, carry.integral, observer.estimate
        ).rotor_speeds
        observer = observer_predicts(observer, measured, command, model)
        integral = integrate_position_error(carry.integral, measured, flat, gains, dt)
        wind = seen.wind if aero else None
        state = jax.lax.fori_loop(
            0, substeps, lambda _, s: step(s, command, h, vehicle, wind), state
        )
        return _Carry(state, integral, observer), (state, command)

    def one(carry: _Carry, seen: DisturbanceSequence) -> tuple:
        last, (states, commands) = jax.lax.scan(control_period, carry, (flats, seen))
        return last, (states, commands)

    return jax.vmap(one)(initial, disturbances) if batched else one(initial, disturbances)


#: Control steps per compiled scan; a flight runs ceil(N / CHUNK) of them.
CHUNK = 512


def _steps(reference: Reference, dt: float, substeps: int, hold: float) -> int:
    if not np.isfinite(dt) or dt <= 0:
        raise ConfigError(f"dt must be a positive number of seconds, got {dt!r}")
    if int(substeps) != substeps or substeps < 1:
        raise ConfigError(f"substeps must be a positive integer, got {substeps!r}")
    if not np.isfinite(hold) or hold < 0:
        raise ConfigError(f"hold must be ≥ 0 seconds, got {hold!r}")
    duration = float(reference.duration)
    if not np.isfinite(duration) or duration <= 0:
        raise TrajectoryError(f"reference.duration must be a positive number, got {duration!r}")
    n = int(np.ceil((duration + hold) / dt - 1e-9))
    if n > MAX_STEPS:
        raise ConfigError(
            f"the flight needs {n:,} control steps of dt = {dt} s, more than {MAX_STEPS:,}; "
            "raise dt"
        )
    return n


def _run(
    reference: Reference,
    airframe: Airframe,
    gains: ControllerGains | None,
    dt: float,
    substeps: int,
    initial_state: QuadState | None,
    hold: float,
    disturbance: DisturbanceConfig | None,
    seeds: list[int] | None,
) -> list[FlightResult]:
    """Fly one flight (``seeds`` None: the config's own seed, unbatched) or one per seed; no
    ``gains`` or ``disturbance``: the defaults (no disturbance)."""
    gains = gains or ControllerGains()
    disturbance = disturbance or DisturbanceConfig()
    n = _steps(reference, dt, substeps, hold)
    vehicle = flown_airframe(airframe, disturbance)
    times = np.arange(n + 1) * dt
    flat = _flat_at(reference, times)
    pad = -n % CHUNK
    controls = FlatOutput(
        *(np.concatenate([x[:n], np.repeat(x[n - 1 : n], pad, axis=0)]) for x in flat)
    )
    batch = [disturbance.seed] if seeds is None else list(seeds)
    sequences = [draw_sequence(disturbance, n + pad, dt, seed) for seed in batch]
    stacked = DisturbanceSequence(*(np.stack(x) for x in zip(*sequences, strict=True)))
    if initial_state is None:
        initial_state = reference_state(reference, airframe)
    aero = bool(disturbance.drag)
    with jax.enable_x64(True):
        state = QuadState(*(jnp.asarray(x, dtype=jnp.float64) for x in initial_state))
        observer = observer_start(state, airframe, jnp.asarray(dt, dtype=jnp.float64))
        carry = _Carry(state, jnp.zeros(3), observer)
        if seeds is not None:
            carry = jax.tree_util.tree_map(lambda x: jnp.repeat(x[None], len(batch), 0), carry)
        axis = 0 if seeds is None else 1
        chunks_states = [QuadState(*(jnp.expand_dims(x, axis) for x in carry.vehicle))]
        chunks_commands = []
        for start in range(0, n + pad, CHUNK):
            window = slice(start, start + CHUNK)
            seen = DisturbanceSequence(
                *(jnp.asarray(x[0, window] if seeds is None else x[:, window]) for x in stacked)
            )
            carry, (states, commands) = _fly(
                carry,
                FlatOutput(*(jnp.asarray(x[window]) for x in controls)),
                airframe,
                vehicle,
                gains,
                jnp.asarray(dt, dtype=jnp.float64),
                seen,
                int(substeps),
                aero,
                seeds is not None,
            )
            chunks_states.append(states)
            chunks_commands.append(commands)
        flown = QuadState(
            *(
                np.concatenate([np.asarray(c) for c in field], axis=axis)
                for field in zip(*chunks_states, strict=True)
            )
        )
        commands = np.concatenate([np.asarray(c) for c in chunks_commands], axis=axis)
    disturbed = vehicle if vehicle != airframe else None
    results = []
    for i in range(len(batch)):
        pick = (lambda x: x[: n + 1]) if seeds is None else (lambda x, i=i: x[i, : n + 1])
        results.append(
            FlightResult(
                times,
                flat.position,
                QuadState(*(pick(x) for x in flown)),
                commands[:n] if seeds is None else commands[i, :n],
                airframe,
                disturbed,
                stacked.wind[i, :n] if aero else None,
            )
        )
    return results


def simulate(
    reference: Reference,
    airframe: Airframe = OS4,
    gains: ControllerGains | None = None,
    dt: float = 0.01,
    *,
    substeps: int = 1,
    initial_state: QuadState | None = None,
    hold: float = 0.0,
    disturbance: DisturbanceConfig | None = None,
) -> FlightResult:
    """Fly ``reference`` from ``initial_state`` (default: exactly on the reference at t = 0) for
    its duration plus ``hold`` seconds, the controller running every ``dt`` seconds, with the
    controller's model ``airframe`` and the ``disturbance`` (default: none, the vehicle is the
    model)."""
    return _run(reference, airframe, gains, dt, substeps, initial_state, hold, disturbance, None)[0]


def simulate_trials(
    reference: Reference,
    airframe: Airframe,
    seeds: list[int],
    gains: ControllerGains | None = None,
    dt: float = 0.01,
    *,
    substeps: int = 1,
    initial_state: QuadState | None = None,
    hold: float = 0.0,
    disturbance: DisturbanceConfig | None = None,
) -> list[FlightResult]:
    """One flight per seed of ``seeds`` (each its own draw of gusts and sensor noise), flown
    together (``vmap``); flight i equals ``simulate`` with ``disturbance.seed = seeds[i]``."""
    if not seeds:
        raise ConfigError("simulate_trials needs at least one seed")
    return _run(
        reference,
        airframe,
        gains,
        dt,
        substeps,
        initial_state,
        hold,
        disturbance,
        [int(s) for s in seeds],
    )


def tilt_deg(attitude: np.ndarray) -> np.ndarray:
    """Angle between body z and world z (degrees) of scalar-last quaternions (..., 4)."""
    x, y = attitude[..., 0], attitude[..., 1]
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)))


def flight_metrics(
    result: FlightResult, cell_size: float | tuple[float, float, float] = 1.0
) -> dict[str, float]:
    """Tracking error, flown length (m and grid cells of ``cell_size`` m), duration, and peaks of
    the thrust actually produced and of the tilt."""
    pos = np.asarray(result.states.position)
    error = np.linalg.norm(pos - result.reference, axis=-1)
    steps = np.diff(pos, axis=0)
    cells = np.broadcast_to(np.asarray(cell_size, dtype=float), (3,))
    omega = np.asarray(result.states.rotor_speeds)
    thrust = result.airframe.thrust_factor * np.sum(omega**2, axis=-1)
    return {
        "rmse_m": float(np.sqrt(np.mean(error**2))),
        "max_error_m": float(np.max(error)),
        "flown_length_m": float(np.sum(np.linalg.norm(steps, axis=-1))),
        "flown_length_cells": float(np.sum(np.linalg.norm(steps / cells, axis=-1))),
        "duration_s": float(result.times[-1]),
        "peak_thrust_n": float(np.max(thrust)),
        "peak_tilt_deg": float(np.max(tilt_deg(np.asarray(result.states.attitude)))),
    }
