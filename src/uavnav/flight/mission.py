"""From a grid path to a flown trajectory: the pipeline behind ``uavnav fly``.

grid path (cells) → moved off the walls and pruned to waypoints whose segments keep the clearance
(:mod:`uavnav.flight.clear_path`) → trapezoidal segment durations → minimum snap → clearance
(midpoints inserted until the whole spline keeps it, bounded between samples) →
feasibility (slowed down until thrust, tilt, body rates and each rotor's thrust are within
limits) → simulated flight, disturbed as ``FlightConfig.disturbance`` says → the ``flight.json``
record of docs/run-folder.md, with the safety numbers: the flown samples' closest approach to any
obstacle cell's box (``min_clearance_m``, metres) against the configured clearance.
:func:`monte_carlo` flies one trajectory under N seeded draws of the disturbance
(``monte_carlo.json``).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, NamedTuple, get_args

import numpy as np

from uavnav.errors import ConfigError
from uavnav.flight.airframe import AIRFRAMES, airframe_by_name
from uavnav.flight.clear_path import clear_waypoints
from uavnav.flight.controller import ControllerGains
from uavnav.flight.disturbance import DisturbanceConfig, flown_airframe
from uavnav.flight.flatness import FeasibilityReport, FlightLimits, feasibility
from uavnav.flight.simulate import FlightResult, flight_metrics, simulate, simulate_trials
from uavnav.maps.geo_origin import GeoOrigin
from uavnav.maps.grid import GridMap
from uavnav.plan.waypoints import as_cells, path_length
from uavnav.records.flight_file import FlightRecord
from uavnav.trajectory.min_snap import MinSnapTrajectory, YawMode
from uavnav.trajectory.safety import (
    StretchResult,
    ensure_clear,
    obstacle_distance,
    stretch_until_feasible,
)
from uavnav.trajectory.timing import optimize_durations, trapezoidal_durations

#: Midpoints :func:`plan_trajectory` may insert to clear a spline (at least; two per waypoint
#: on a longer path).
CLEARANCE_INSERTIONS = 32

#: Sampling rate of ``t``, ``reference`` and ``flown`` in flight.json (docs/run-folder.md).
RECORD_RATE_HZ = 50.0


@dataclass(frozen=True)
class FlightConfig:
    """How a grid path becomes a flown trajectory. Values marked assumed are our choice."""

    v_max: float = 1.0
    """Cruise speed of the trapezoidal timing (m/s); assumed."""
    a_max: float = 1.0
    """Acceleration of the trapezoidal timing (m/s²); assumed."""
    clearance: float = 0.2
    """Distance the trajectory keeps from the obstacle cells' boxes and the map's boundary (m),
    at any cell size: a path nearer than that is moved off the walls, or refused where the map
    has no room for it (:mod:`uavnav.flight.clear_path`); assumed."""
    dt: float = 0.01
    """Control period of the simulated flight (s); 100 Hz like RotorPy's examples."""
    substeps: int = 1
    """RK4 integration steps per control period."""
    airframe: str = "os4"
    """Airframe preset: 'os4' (the paper's, Bouabdallah) or 'hummingbird' (RotorPy's)."""
    gains: ControllerGains = field(default_factory=ControllerGains)
    """SE(3) controller gains."""
    limits: FlightLimits = field(default_factory=FlightLimits)
    """Feasibility bounds the trajectory is slowed down to meet."""
    export_origin: GeoOrigin = field(default_factory=GeoOrigin)
    """Where the map's metric origin lies on Earth for QGroundControl exports (WGS84); assumed
    (PX4's simulation home, Zurich). Checked when the config is built, before any flight."""
    export_rate_hz: float = 100.0
    """Sampling rate of the exported trajectory CSV (Hz)."""
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    """Wind, gusts, drag, model error and sensor noise of the simulated flight (all off)."""
    yaw: YawMode = "hold"
    """Heading of the trajectory: "hold" keeps the start's (0 rad), "velocity" faces the
    direction of travel at every waypoint (assumed)."""
    optimize_timing: bool = False
    """Redistribute the trapezoidal segment times, their total fixed, to lower the snap (before
    the feasibility stretching); assumed off."""

    def __post_init__(self) -> None:
        for name in ("v_max", "a_max", "dt", "export_rate_hz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"flight.{name} must be a positive number, got {value!r}")
        if not (math.isfinite(self.clearance) and self.clearance >= 0):
            raise ConfigError(f"flight.clearance must be ≥ 0 metres, got {self.clearance!r}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ConfigError(f"flight.substeps must be a positive integer, got {self.substeps}")
        if self.airframe not in AIRFRAMES:
            raise ConfigError(
                f"flight.airframe {self.airframe!r} is unknown; choose one of {sorted(AIRFRAMES)}"
            )
        flown_airframe(AIRFRAMES[self.airframe], self.disturbance)  # drag known, vehicle valid
        if self.yaw not in get_args(YawMode):
            choices = list(get_args(YawMode))
            raise ConfigError(f"flight.yaw must be one of {choices}, got {self.yaw!r}")


class Flight(NamedTuple):
    """One flown path: its flight.json record, the trajectory it tracked and the raw flight."""

    record: FlightRecord
    trajectory: MinSnapTrajectory
    result: FlightResult


def _timing_limit(waypoints_m: np.ndarray, config: FlightConfig) -> str:
    """Which bound of the trapezoidal timing binds: v_max if any segment is long enough to
    cruise, else a_max."""
    lengths = np.linalg.norm(np.diff(waypoints_m, axis=0), axis=1)
    return "v_max" if np.any(lengths >= config.v_max**2 / config.a_max) else "a_max"


def resample(times: np.ndarray, values: np.ndarray, rate_hz: float) -> tuple[np.ndarray, ...]:
    """Times every 1/``rate_hz`` s (the last one kept) and the (n, 3) values interpolated there:
    flight.json's ``t``, ``reference`` and ``flown``."""
    n = math.floor(times[-1] * rate_hz + 1e-9)
    t = np.arange(n + 1) / rate_hz
    if times[-1] - t[-1] > 1e-9:
        t = np.append(t, times[-1])
    return t, np.stack([np.interp(t, times, values[:, i]) for i in range(3)], axis=-1)


class Planned(NamedTuple):
    """A grid path made into a clear, feasible trajectory (before any flight)."""

    path: np.ndarray
    waypoints_cells: np.ndarray
    waypoints_m: np.ndarray
    trajectory: MinSnapTrajectory
    stretched: StretchResult
    insertions: int
    feasibility: FeasibilityReport


class Smoothed(NamedTuple):
    """Metric waypoints made into a clear, feasible trajectory: the half of a flight that
    ``uavnav trajectory`` runs on a waypoints file."""

    trajectory: MinSnapTrajectory
    stretched: StretchResult
    insertions: int
    feasibility: FeasibilityReport


def smooth_waypoints(
    waypoints_m: np.ndarray, config: FlightConfig, grid: GridMap | None = None
) -> Smoothed:
    """Trapezoidal timing (optimized with ``config.optimize_timing``) → minimum snap with
    ``config.yaw`` → with ``grid``, midpoints inserted until it keeps ``config.clearance`` →
    slowed down until feasible: what both ``uavnav fly`` and ``uavnav trajectory`` do to
    waypoints, so the same waypoints give the same polynomial."""
    airframe = airframe_by_name(config.airframe)

    def build(points: np.ndarray) -> MinSnapTrajectory:
        durations = trapezoidal_durations(points, config.v_max, config.a_max)
        if config.optimize_timing:
            durations = optimize_durations(points, durations, total_fixed=True).durations
        return MinSnapTrajectory.through(points, durations, yaw=config.yaw)

    def check(trajectory: MinSnapTrajectory) -> str | None:
        report = feasibility(trajectory, airframe, config.limits)
        return None if report.feasible else report.active_limit

    if grid is None:
        trajectory, insertions = build(np.asarray(waypoints_m, dtype=float)), 0
    else:
        # each segment may need its own midpoints: a long path gets a budget in proportion
        budget = max(CLEARANCE_INSERTIONS, 2 * len(waypoints_m))
        clear = ensure_clear(build, waypoints_m, grid, config.clearance, max_insertions=budget)
        trajectory, insertions = clear.trajectory, clear.insertions
    stretched = stretch_until_feasible(trajectory.time_scaled, check)
    report = feasibility(stretched.trajectory, airframe, config.limits)
    return Smoothed(stretched.trajectory, stretched, insertions, report)


def plan_trajectory(grid: GridMap, cells: object, config: FlightConfig) -> Planned:
    """Prune, smooth, clear and slow the grid path ``cells`` (K, 3) into a trajectory."""
    path = as_cells(cells, "grid path")
    waypoints_cells = clear_waypoints(grid, path, config.clearance)
    waypoints_m = grid.to_metric(waypoints_cells)
    smoothed = smooth_waypoints(waypoints_m, config, grid)
    return Planned(
        path,
        waypoints_cells,
        waypoints_m,
        smoothed.trajectory,
        smoothed.stretched,
        smoothed.insertions,
        smoothed.feasibility,
    )


def safety_numbers(grid: GridMap, result: FlightResult, clearance_m: float) -> dict[str, Any]:
    """Closest approach of every flown sample (at the control rate) to an obstacle cell, and
    whether the flight came closer than ``clearance_m`` or hit something (a sample inside an
    obstacle cell or outside the mapped volume)."""
    flown = np.asarray(result.states.position)
    distance = obstacle_distance(grid, flown)
    closest = float(np.min(distance))
    outside = bool(np.any(~grid.in_grid(grid.to_cell(flown))))
    return {
        "min_clearance_m": round(closest, 6) if math.isfinite(closest) else None,
        "clearance_m": clearance_m,
        "below_clearance": bool(closest < clearance_m) or outside,
        "collision": bool(closest <= 0.0) or outside,
    }


def _record(
    grid: GridMap,
    planned: Planned,
    result: FlightResult,
    config: FlightConfig,
    label: str,
    seed: int | None,
) -> FlightRecord:
    metrics = flight_metrics(result, grid.cell_size)
    t, reference = resample(result.times, result.reference, RECORD_RATE_HZ)
    _, flown = resample(result.times, np.asarray(result.states.position), RECORD_RATE_HZ)
    stretched = planned.stretched
    active = stretched.active_bound if stretched.factor > 1.0 else None
    disturbance = config.disturbance
    return FlightRecord(
        label=label,
        seed=seed,
        airframe=result.airframe.name,
        grid_path=planned.path,
        waypoints_cells=planned.waypoints_cells,
        waypoints_m=np.round(planned.waypoints_m, 6),
        planned_length_cells=round(path_length(planned.waypoints_cells), 6),
        planned_length_m=round(path_length(planned.waypoints_m), 6),
        flown_length_m=round(metrics["flown_length_m"], 6),
        duration_s=round(metrics["duration_s"], 6),
        rmse_m=metrics["rmse_m"],
        max_error_m=metrics["max_error_m"],
        **safety_numbers(grid, result, config.clearance),
        disturbance=None
        if not disturbance.active
        else {"seed": disturbance.seed, **changed_disturbance(disturbance)},
        snap_cost=float(planned.trajectory.snap_cost()),
        peak_thrust_n=round(metrics["peak_thrust_n"], 6),
        peak_tilt_deg=round(metrics["peak_tilt_deg"], 6),
        reference_peak_body_rate=round(planned.feasibility.peak_body_rate, 6),
        reference_peak_rotor_thrust_fraction=round(
            planned.feasibility.peak_rotor_thrust_fraction, 6
        ),
        time_scale=round(stretched.factor, 6),
        clearance_insertions=planned.insertions,
        active_limit=active or _timing_limit(planned.waypoints_m, config),
        t=np.round(t, 6),
        reference=np.round(reference, 6),
        flown=np.round(flown, 6),
    )


def changed_disturbance(disturbance: DisturbanceConfig) -> dict[str, Any]:
    """The disturbance's fields that differ from the defaults (seed aside)."""
    from uavnav.config.convert import to_dict

    default = to_dict(DisturbanceConfig())
    return {k: v for k, v in to_dict(disturbance).items() if k != "seed" and v != default[k]}


def fly(
    grid: GridMap,
    cells: object,
    config: FlightConfig | None = None,
    label: str = "path",
    seed: int | None = None,
) -> Flight:
    """Turn the grid path ``cells`` (K, 3) into a trajectory, fly it, and describe the flight."""
    config = config or FlightConfig()
    planned = plan_trajectory(grid, cells, config)
    airframe = airframe_by_name(config.airframe)
    result = simulate(
        planned.trajectory,
        airframe,
        config.gains,
        config.dt,
        substeps=int(config.substeps),
        disturbance=config.disturbance,
    )
    return Flight(_record(grid, planned, result, config, label, seed), planned.trajectory, result)


#: Most Monte-Carlo trials flown together in one vmapped batch (bounds the memory).
TRIAL_BATCH = 50


def trial_flights(
    trajectory: Any, config: FlightConfig, trials: int
) -> Iterator[tuple[int, FlightResult]]:
    """(disturbance seed, flight) of ``trajectory`` under ``trials`` draws of the disturbance
    (seeds ``disturbance.seed`` … ``+ trials − 1``), flown TRIAL_BATCH at a time under vmap."""
    airframe = airframe_by_name(config.airframe)
    first = config.disturbance.seed
    seeds = list(range(first, first + int(trials)))
    for start in range(0, len(seeds), TRIAL_BATCH):
        batch = seeds[start : start + TRIAL_BATCH]
        results = simulate_trials(
            trajectory,
            airframe,
            batch,
            config.gains,
            config.dt,
            substeps=int(config.substeps),
            disturbance=config.disturbance,
        )
        yield from zip(batch, results, strict=True)


def monte_carlo(
    grid: GridMap,
    cells: object,
    config: FlightConfig,
    trials: int,
    label: str = "path",
    seed: int | None = None,
) -> dict[str, Any]:
    """Fly the trajectory of ``cells`` under ``trials`` draws of the disturbance (seeds
    ``disturbance.seed`` … ``+ trials − 1``): collision rate, share below the clearance, p50/p95
    of the RMSE and maximum error, and the min-clearance distribution, with every trial's
    numbers and its flown track (top view at 10 Hz, for the figure)."""
    if int(trials) != trials or trials < 1:
        raise ConfigError(f"--trials must be a positive integer, got {trials!r}")
    planned = plan_trajectory(grid, cells, config)
    airframe = airframe_by_name(config.airframe)
    first = config.disturbance.seed
    seeds = list(range(first, first + int(trials)))
    rows = []
    for trial_seed, result in trial_flights(planned.trajectory, config, trials):
        metrics = flight_metrics(result, grid.cell_size)
        safety = safety_numbers(grid, result, config.clearance)
        every = max(1, round(0.1 / config.dt))
        rows.append(
            {
                "seed": trial_seed,
                "rmse_m": metrics["rmse_m"],
                "max_error_m": metrics["max_error_m"],
                "min_clearance_m": safety["min_clearance_m"],
                "below_clearance": safety["below_clearance"],
                "collision": safety["collision"],
                "flown_xy": np.round(np.asarray(result.states.position)[::every, :2], 4).tolist(),
            }
        )

    def quantiles(key: str) -> dict[str, float | None]:
        values = np.array([r[key] for r in rows if r[key] is not None], dtype=float)
        if values.size == 0:
            return {"min": None, "p5": None, "p50": None, "p95": None, "max": None}
        return {
            name: float(np.quantile(values, q))
            for name, q in (("min", 0.0), ("p5", 0.05), ("p50", 0.5), ("p95", 0.95), ("max", 1.0))
        }

    return {
        "label": label,
        "seed": seed,
        "airframe": airframe.name,
        "trials": len(rows),
        "seeds": seeds,
        "random": config.disturbance.random,
        "disturbance": {"seed": first, **changed_disturbance(config.disturbance)},
        "clearance_m": config.clearance,
        "collision_rate": float(np.mean([r["collision"] for r in rows])),
        "below_clearance_rate": float(np.mean([r["below_clearance"] for r in rows])),
        "rmse_m": quantiles("rmse_m"),
        "max_error_m": quantiles("max_error_m"),
        "min_clearance_m": quantiles("min_clearance_m"),
        "duration_s": round(float(planned.trajectory.duration), 6),
        "reference_xy": np.round(
            planned.trajectory.position.evaluate(
                np.linspace(0.0, float(planned.trajectory.duration), 200)
            )[:, :2],
            4,
        ).tolist(),
        "per_trial": rows,
    }


def fly_path(
    grid: GridMap,
    cells: object,
    config: FlightConfig | None = None,
    label: str = "path",
    seed: int | None = None,
) -> FlightRecord:
    """The ``flight.json`` record of flying the grid path ``cells`` (see :func:`fly`)."""
    return fly(grid, cells, config, label, seed).record
