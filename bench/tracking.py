"""Tracking bench: uavnav's SE(3) controller + model against RotorPy's SE3Control + Multirotor.

Both fly the same two references at 100 Hz with RotorPy's Hummingbird parameters:

- a 12-waypoint seeded random walk through a minimum-snap spline (uavnav.trajectory), 1 m/s mean
  speed (each segment's duration = its length / 1 m/s);
- a 2 m radius horizontal circle at a constant 1 m/s, one lap.

Each vehicle starts exactly on the reference (position, velocity, attitude, body rates). The first
table runs both undisturbed: RotorPy with aerodynamic drag off and motor noise off. uavnav's
steps/second excludes the one-off JIT compile (printed separately); RotorPy's loop is the bare
``controller.update`` / ``vehicle.step`` loop (no IMU, mocap or estimator), so its rate is an
upper bound of what ``rotorpy.simulate`` reaches.

The second table flies the Goal condition of docs/flight-disturbances.md on the walk, the circle
and the ``paper`` map's A* trajectory: steady wind 3 m/s along +x, 1 m/s gusts, drag on, the
vehicle 20 % heavier than the controller's model. RotorPy's ``Multirotor`` flies with
``aero=True`` (its drag with its coefficients) and mass × 1.2 under its ``SE3Control`` with the
nominal parameters, fed (a) the very wind sequence uavnav flies (steady + seeded
Ornstein–Uhlenbeck gust, per control step, through a RotorPy wind profile) and (b) RotorPy's own
``DrydenGust`` with mean (3, 0, 0) and ``sig_wind`` 1 m/s, seeded through ``np.random.seed``
(its realised gust standard deviation is printed: the Dryden filter is driven by uniform
noise, so it is not the ``sig_wind`` given). uavnav flies with its default gains (disturbance
observer at 10 rad/s), with integral action instead (k_i = 36, observer off) and with the PD
law alone.

Run: ``.venv/bin/python bench/tracking.py [--seed 0] [--repeats 3]``. Needs ``rotorpy==3.0.0``.
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np

from uavnav.flight.airframe import HUMMINGBIRD
from uavnav.flight.controller import ControllerGains
from uavnav.flight.disturbance import DisturbanceConfig, draw_sequence
from uavnav.flight.quadrotor import QuadState, hover_state
from uavnav.flight.references import Circle
from uavnav.flight.simulate import flight_metrics, reference_state, simulate
from uavnav.trajectory.flat import Reference
from uavnav.trajectory.min_snap import MinSnapTrajectory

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


#: The Goal condition of docs/flight-disturbances.md.
GOAL = DisturbanceConfig(wind=3.0, wind_direction_deg=0.0, gust=1.0, drag=True, mass_error=0.2)


def fly_uavnav(
    reference: Reference,
    from_rest: bool,
    repeats: int,
    disturbance: DisturbanceConfig | None = None,
    gains: ControllerGains | None = None,
) -> tuple[dict, float, float, np.ndarray]:
    start = start_state(reference, from_rest)

    def run():
        return simulate(
            reference, HUMMINGBIRD, gains, dt=DT, initial_state=start, disturbance=disturbance
        )

    t0 = time.perf_counter()
    result = run()
    first = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = run()
        best = min(best, time.perf_counter() - t0)
    flown = np.asarray(result.states.position)
    return flight_metrics(result), len(result.commands) / best, first, flown


class _Sequence:
    """A RotorPy wind profile replaying a per-control-step wind sequence (m/s, world frame)."""

    def __init__(self, wind: np.ndarray) -> None:
        self.wind = wind

    def update(self, t: float, position: np.ndarray) -> np.ndarray:
        del position
        return self.wind[min(round(t / DT), len(self.wind) - 1)]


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


def fly_rotorpy(
    reference: Reference,
    from_rest: bool,
    motor_noise: bool,
    wind_profile: object | None = None,
    mass_error: float = 0.0,
) -> tuple[dict, float, np.ndarray, np.ndarray]:
    """RotorPy's SE3Control + Multirotor; with ``wind_profile`` (a RotorPy wind object) the
    vehicle has aero=True and mass × (1 + mass_error), the controller the nominal parameters."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.hummingbird_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    params = copy.deepcopy(quad_params)
    if not motor_noise:
        params["motor_noise_std"] = 0.0
    nominal = copy.deepcopy(params)
    params["mass"] = params["mass"] * (1.0 + mass_error)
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
        params,
        initial_state=state,
        control_abstraction="cmd_motor_speeds",
        aero=wind_profile is not None,
    )
    controller = SE3Control(nominal)
    n = int(np.ceil(reference.duration / DT - 1e-9))
    flats = [_rotorpy_flat(reference, k * DT) for k in range(n + 1)]
    positions, winds = [state["x"]], []
    t0 = time.perf_counter()
    for k in range(n):
        if wind_profile is not None:
            state["wind"] = wind_profile.update(k * DT, state["x"])
            winds.append(state["wind"])
        command = controller.update(k * DT, state, flats[k])
        state = vehicle.step(state, command, DT)
        positions.append(state["x"])
    elapsed = time.perf_counter() - t0
    pos = np.array(positions)
    ref = np.array([f["x"] for f in flats])
    error = np.linalg.norm(pos - ref, axis=1)
    metrics = {"rmse_m": float(np.sqrt(np.mean(error**2))), "max_error_m": float(error.max())}
    return metrics, n / elapsed, pos, np.array(winds).reshape(-1, 3)


def paper_astar() -> tuple[MinSnapTrajectory, object]:
    """The ``paper`` map's A* path as ``uavnav fly`` makes it for the Hummingbird, and the map."""
    from uavnav.flight.mission import FlightConfig, plan_trajectory
    from uavnav.maps import load_map
    from uavnav.plan.astar import astar

    grid = load_map("paper")
    planned = plan_trajectory(grid, astar(grid).cells, FlightConfig(airframe="hummingbird"))
    return planned.trajectory, grid


def _rotorpy_dryden() -> type:
    """RotorPy's numpy ``DrydenGust``. RotorPy 3.0.0's ``wind/dryden_utils.py`` imports torch at
    the top for its batched classes (and ``dryden_winds.py`` builds torch default arguments),
    though the numpy classes never use it; without torch, an empty stand-in lets them import."""
    import sys
    import types

    try:
        import torch  # noqa: F401
    except ImportError:
        stand_in = types.ModuleType("torch")
        stand_in.tensor = lambda *args, **kwargs: None
        sys.modules["torch"] = stand_in
        try:  # only while RotorPy imports: scipy and others look for a real torch there
            from rotorpy.wind.dryden_winds import DrydenGust
        finally:
            del sys.modules["torch"]
        return DrydenGust
    from rotorpy.wind.dryden_winds import DrydenGust

    return DrydenGust


def goal_table(args: argparse.Namespace, walk: Reference, ring: Reference) -> None:
    DrydenGust = _rotorpy_dryden()

    from uavnav.trajectory.safety import obstacle_distance

    paper, grid = paper_astar()
    disturbance = DisturbanceConfig(**{**vars(GOAL), "seed": args.seed})
    print()
    print(
        f"Goal condition: wind {GOAL.wind} m/s along +x, gust {GOAL.gust} m/s (OU, tau "
        f"{GOAL.gust_time_constant} s), drag on, vehicle mass +{100 * GOAL.mass_error:.0f} %, "
        f"seed {args.seed}; min clearance on the paper map only"
    )
    print(f"{'case':<8} {'sim':<32} {'RMSE cm':>8} {'max cm':>8} {'clear m':>8} {'steps/s':>9}")
    pd_only = ControllerGains(integral=(0.0, 0.0, 0.0), observer_bandwidth=0.0)
    integral = ControllerGains(integral=(36.0, 36.0, 36.0), observer_bandwidth=0.0)
    for name, ref in (("walk", walk), ("circle", ring), ("paper", paper)):
        clearance = (
            (lambda p: float(np.min(obstacle_distance(grid, p))))
            if name == "paper"
            else (lambda p: float("nan"))
        )
        ours, ours_sps, first, flown = fly_uavnav(ref, False, args.repeats, disturbance)
        pd, _, _, pd_flown = fly_uavnav(ref, False, 0, disturbance, pd_only)
        held, _, _, held_flown = fly_uavnav(ref, False, 0, disturbance, integral)
        n = len(np.arange(int(np.ceil(ref.duration / DT - 1e-9))))
        wind = draw_sequence(disturbance, n, DT).wind
        same, same_sps, same_flown, _ = fly_rotorpy(
            ref, False, args.rotorpy_motor_noise, _Sequence(wind), GOAL.mass_error
        )
        np.random.seed(args.seed)
        dryden = DrydenGust(dt=DT, avg_wind=GOAL.steady_wind, sig_wind=np.full(3, GOAL.gust))
        own, own_sps, own_flown, own_wind = fly_rotorpy(
            ref, False, args.rotorpy_motor_noise, dryden, GOAL.mass_error
        )
        rows = (
            ("uavnav SE3 + observer (default)", ours, ours_sps, flown),
            ("uavnav SE3 + integral k_i 36", held, float("nan"), held_flown),
            ("uavnav SE3, PD only", pd, float("nan"), pd_flown),
            ("rotorpy SE3, same wind", same, same_sps, same_flown),
            ("rotorpy SE3, its Dryden", own, own_sps, own_flown),
        )
        for sim, m, sps, pos in rows:
            print(
                f"{name:<8} {sim:<32} {100 * m['rmse_m']:>8.3f} {100 * m['max_error_m']:>8.3f} "
                f"{clearance(pos):>8.3f} {sps:>9.0f}"
            )
        gust_std = np.std(own_wind - GOAL.steady_wind, axis=0)
        print(
            f"{name:<8} ratio    RMSE uavnav/rotorpy (same wind) = "
            f"{ours['rmse_m'] / same['rmse_m']:.3g}, max error "
            f"{ours['max_error_m'] / same['max_error_m']:.3g}, steps/s "
            f"{ours_sps / same_sps:.0f}x (first uavnav call incl. compile {first:.2f} s); "
            f"RotorPy Dryden gust std over the flight {np.round(gust_std, 3).tolist()} m/s"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="seed of the random walk")
    parser.add_argument("--repeats", type=int, default=3, help="timed uavnav runs (best kept)")
    parser.add_argument(
        "--rotorpy-motor-noise",
        action="store_true",
        help="keep RotorPy's default motor noise (50 rad/s std); off by default",
    )
    parser.add_argument(
        "--no-goal", action="store_true", help="skip the Goal-condition (disturbed) table"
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
        ours, ours_sps, first, _ = fly_uavnav(ref, from_rest, args.repeats)
        theirs, theirs_sps, _, _ = fly_rotorpy(ref, from_rest, args.rotorpy_motor_noise)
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
    if not args.no_goal:
        goal_table(args, walk, ring)


if __name__ == "__main__":
    main()
