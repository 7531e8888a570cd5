"""Tracking bench: uavnav's SE(3) controller + model against RotorPy's SE3Control + Multirotor.

Both fly the same two references at 100 Hz with RotorPy's Hummingbird parameters:

- a 12-waypoint seeded random walk through a minimum-snap spline (uavnav.trajectory), 1 m/s mean
  speed (each segment's duration = its length / 1 m/s);
- a 2 m radius horizontal circle at a constant 1 m/s, one lap.

Each vehicle starts exactly on the reference (position, velocity, attitude, body rates). RotorPy
runs with aerodynamic drag off and motor noise off (uavnav models neither). uavnav's
steps/second excludes the one-off JIT compile (printed separately); RotorPy's loop is the bare
``controller.update`` / ``vehicle.step`` loop (no IMU, mocap or estimator), so its rate is an
upper bound of what ``rotorpy.simulate`` reaches.

Run: ``.venv/bin/python bench/tracking.py [--seed 0] [--repeats 3]``. Needs ``rotorpy==3.0.0``.
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np

from uavnav.flight.quadrotor import HUMMINGBIRD, QuadState, hover_state
from uavnav.flight.references import Circle
from uavnav.flight.simulate import flight_metrics, reference_state, simulate
from uavnav.trajectory.flat import Reference
from uavnav.trajectory.min_derivative import MinSnapTrajectory

DT = 0.01
MEAN_SPEED = 1.0


def random_walk(seed: int, n_waypoints: int = 12) -> MinSnapTrajectory:
    """Steps of 1-2 m in uniformly random directions, timed at MEAN_SPEED."""
    rng = np.random.default_rng(seed)
    directions = rng.normal(size=(n_waypoints - 1, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    steps = directions * rng.uniform(1.0, 2.0, size=(n_waypoints - 1, 1))
    waypoints = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)]) + np.array([0.0, 0.0, 2.0])
    durations = np.linalg.norm(steps, axis=1) / MEAN_SPEED
    return MinSnapTrajectory.through(waypoints, durations)


def circle() -> Circle:
    radius = 2.0
    return Circle(
        center=(0.0, 0.0, 2.0),
        radius=radius,
        speed=MEAN_SPEED,
        duration=2 * np.pi * radius / MEAN_SPEED,
    )


def start_state(reference: Reference, from_rest: bool) -> QuadState:
    """On the reference at t = 0, or hovering at rest at its first point."""
    if from_rest:
        return hover_state(HUMMINGBIRD, reference.flat(0.0).position)
    return reference_state(reference, HUMMINGBIRD)


def fly_uavnav(reference: Reference, from_rest: bool, repeats: int) -> tuple[dict, float, float]:
    start = start_state(reference, from_rest)
    t0 = time.perf_counter()
    result = simulate(reference, HUMMINGBIRD, dt=DT, initial_state=start)
    first = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = simulate(reference, HUMMINGBIRD, dt=DT, initial_state=start)
        best = min(best, time.perf_counter() - t0)
    return flight_metrics(result), len(result.commands) / best, first


def _rotorpy_flat(reference: Reference, t: float) -> dict:
    f = reference.flat(np.array([t]))
    return {
        "x": f.position[0],
        "x_dot": f.velocity[0],
        "x_ddot": f.acceleration[0],
        "x_dddot": f.jerk[0],
        "x_ddddot": f.snap[0],
        "yaw": float(f.yaw[0]),
        "yaw_dot": float(f.yaw_rate[0]),
        "yaw_ddot": float(f.yaw_acceleration[0]),
    }


def fly_rotorpy(reference: Reference, from_rest: bool, motor_noise: bool) -> tuple[dict, float]:
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.hummingbird_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    params = copy.deepcopy(quad_params)
    if not motor_noise:
        params["motor_noise_std"] = 0.0
    start = start_state(reference, from_rest)
    state = {
        "x": np.asarray(start.position, dtype=float),
        "v": np.asarray(start.velocity, dtype=float),
        "q": np.asarray(start.attitude, dtype=float),
        "w": np.asarray(start.body_rates, dtype=float),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, np.sqrt(params["mass"] * 9.81 / (4 * params["k_eta"]))),
    }
    vehicle = Multirotor(
        params, initial_state=state, control_abstraction="cmd_motor_speeds", aero=False
    )
    controller = SE3Control(params)
    n = int(np.ceil(reference.duration / DT - 1e-9))
    flats = [_rotorpy_flat(reference, k * DT) for k in range(n + 1)]
    positions = [state["x"]]
    t0 = time.perf_counter()
    for k in range(n):
        command = controller.update(k * DT, state, flats[k])
        state = vehicle.step(state, command, DT)
        positions.append(state["x"])
    elapsed = time.perf_counter() - t0
    pos = np.array(positions)
    ref = np.array([f["x"] for f in flats])
    error = np.linalg.norm(pos - ref, axis=1)
    metrics = {"rmse_m": float(np.sqrt(np.mean(error**2))), "max_error_m": float(error.max())}
    return metrics, n / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="seed of the random walk")
    parser.add_argument("--repeats", type=int, default=3, help="timed uavnav runs (best kept)")
    parser.add_argument(
        "--rotorpy-motor-noise",
        action="store_true",
        help="keep RotorPy's default motor noise (50 rad/s std); off by default",
    )
    args = parser.parse_args()
    walk, ring = random_walk(args.seed), circle()
    cases = [
        ("walk", walk, False),
        ("circle", ring, False),
        ("circle rest", ring, True),
    ]
    print(
        f"Hummingbird, {1 / DT:.0f} Hz control, references at {MEAN_SPEED} m/s mean speed; "
        "'rest': start hovering at the first point instead of on the reference (the walk starts "
        "at rest anyway)"
    )
    print(
        f"{'case':<12} {'sim':<8} {'duration s':>10} {'RMSE cm':>10} {'max cm':>10} {'steps/s':>9}"
    )
    for name, ref, from_rest in cases:
        ours, ours_sps, first = fly_uavnav(ref, from_rest, args.repeats)
        theirs, theirs_sps = fly_rotorpy(ref, from_rest, args.rotorpy_motor_noise)
        for sim, m, sps in (("uavnav", ours, ours_sps), ("rotorpy", theirs, theirs_sps)):
            print(
                f"{name:<12} {sim:<8} {ref.duration:>10.2f} {100 * m['rmse_m']:>10.4g} "
                f"{100 * m['max_error_m']:>10.4g} {sps:>9.0f}"
            )
        print(
            f"{name:<12} ratio    RMSE uavnav/rotorpy = {ours['rmse_m'] / theirs['rmse_m']:.3g}, "
            f"max error {ours['max_error_m'] / theirs['max_error_m']:.3g}, "
            f"steps/s {ours_sps / theirs_sps:.0f}x "
            f"(first uavnav call incl. compile {first:.2f} s)"
        )


if __name__ == "__main__":
    main()
