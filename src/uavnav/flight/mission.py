"""From a grid path to a flown trajectory: the pipeline behind ``uavnav fly``.

grid path (cells) → line-of-sight pruning → metric waypoints → trapezoidal segment durations →
minimum snap → clearance (midpoints inserted until the spline stays clear of obstacles) →
feasibility (slowed down until thrust, tilt and body rates are within limits) → simulated flight
→ the ``flight.json`` record of docs/run-folder.md.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from uavnav.errors import ConfigError
from uavnav.export.qgc import GeoOrigin
from uavnav.flight.controller import ControllerGains
from uavnav.flight.flatness import FlightLimits, feasibility
from uavnav.flight.quadrotor import AIRFRAMES, airframe_by_name
from uavnav.flight.simulate import FlightResult, flight_metrics, simulate
from uavnav.maps.grid import GridMap
from uavnav.plan.astar import astar
from uavnav.plan.waypoints import as_cells, path_length, prune_waypoints
from uavnav.trajectory.min_derivative import MinSnapTrajectory
from uavnav.trajectory.safety import ClearanceMap, ensure_clear, stretch_until_feasible
from uavnav.trajectory.timing import trapezoidal_durations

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
    """Distance the trajectory keeps from obstacles and the map's boundary (m); below half the
    smallest cell edge, since cell centres are that close to a neighbour's face; assumed."""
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


class Flight(NamedTuple):
    """One flown path: its flight.json record, the trajectory it tracked and the raw flight."""

    record: dict[str, Any]
    trajectory: MinSnapTrajectory
    result: FlightResult


def _timing_limit(waypoints_m: np.ndarray, config: FlightConfig) -> str:
    """Which bound of the trapezoidal timing binds: v_max if any segment is long enough to
    cruise, else a_max."""
    lengths = np.linalg.norm(np.diff(waypoints_m, axis=0), axis=1)
    return "v_max" if np.any(lengths >= config.v_max**2 / config.a_max) else "a_max"


def _segment_clear(field: ClearanceMap, a: np.ndarray, b: np.ndarray, spacing: float) -> bool:
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / spacing)) + 1)
    s = np.linspace(0.0, 1.0, n)[:, None]
    return bool(np.all(field.is_safe(a + s * (b - a))))


def clear_waypoints(grid: GridMap, path: np.ndarray, clearance_m: float) -> np.ndarray:
    """Waypoint cells whose straight segments keep ``clearance_m`` metres from obstacles.

    Starts from the line-of-sight pruning of :mod:`uavnav.plan.waypoints`, whose segments may
    graze an obstacle's corner (its clearance is a cell inflation, none below one cell). Each
    such segment is replaced by the cells between its ends, re-pruned greedily against the metric
    clearance; where the path has no cells in between (any-angle vertices), by the 6-connected
    A* path joining the two ends. Steps between face-adjacent cell centres are always clear for
    a clearance below half a cell, so this terminates.
    """
    field = ClearanceMap(grid, clearance_m)
    spacing = 0.05 * min(grid.cell_size)
    pruned = prune_waypoints(grid.occupancy, path)
    index = []
    k = 0
    for cell in pruned:  # positions of the pruned cells in the path (a subsequence)
        while not np.array_equal(path[k], cell):
            k += 1
        index.append(k)
    out = [pruned[0]]
    for i, j in itertools.pairwise(index):
        a, b = path[i], path[j]
        if _segment_clear(field, grid.to_metric(a), grid.to_metric(b), spacing):
            out.append(b)
            continue
        if j > i + 1:
            sub = path[i : j + 1]
        else:
            sub = astar(grid.replace(start=tuple(a), goal=tuple(b))).cells
        start = 0
        while start < len(sub) - 1:
            nxt = start + 1
            for cand in range(len(sub) - 1, start + 1, -1):
                if _segment_clear(
                    field, grid.to_metric(sub[start]), grid.to_metric(sub[cand]), spacing
                ):
                    nxt = cand
                    break
            out.append(sub[nxt])
            start = nxt
    return np.array(out, dtype=np.int64)


def _resample(times: np.ndarray, values: np.ndarray, rate_hz: float) -> tuple[np.ndarray, ...]:
    n = math.floor(times[-1] * rate_hz + 1e-9)
    t = np.arange(n + 1) / rate_hz
    if times[-1] - t[-1] > 1e-9:
        t = np.append(t, times[-1])
    return t, np.stack([np.interp(t, times, values[:, i]) for i in range(3)], axis=-1)


def fly(
    grid: GridMap,
    cells: object,
    config: FlightConfig | None = None,
    label: str = "path",
    seed: int | None = None,
) -> Flight:
    """Turn the grid path ``cells`` (K, 3) into a trajectory, fly it, and describe the flight."""
    config = config or FlightConfig()
    half_cell = 0.5 * min(grid.cell_size)
    if config.clearance >= half_cell:
        raise ConfigError(
            f"flight.clearance {config.clearance} m must be below half the smallest cell edge "
            f"({half_cell} m) of map {grid.name!r}: cell centres are that close to obstacles"
        )
    airframe = airframe_by_name(config.airframe)
    path = as_cells(cells, "grid path")
    waypoints_cells = clear_waypoints(grid, path, config.clearance)
    waypoints_m = grid.to_metric(waypoints_cells)

    def build(points: np.ndarray) -> MinSnapTrajectory:
        return MinSnapTrajectory.through(
            points, trapezoidal_durations(points, config.v_max, config.a_max)
        )

    def check(trajectory: MinSnapTrajectory) -> str | None:
        report = feasibility(trajectory, airframe, config.limits)
        return None if report.feasible else report.active_limit

    clear = ensure_clear(build, waypoints_m, grid, config.clearance)
    stretched = stretch_until_feasible(clear.trajectory.time_scaled, check)
    trajectory = stretched.trajectory
    result = simulate(trajectory, airframe, config.gains, config.dt, substeps=int(config.substeps))
    metrics = flight_metrics(result, grid.cell_size)
    report = feasibility(trajectory, airframe, config.limits)
    t, reference = _resample(result.times, result.reference, RECORD_RATE_HZ)
    _, flown = _resample(result.times, np.asarray(result.states.position), RECORD_RATE_HZ)
    active = stretched.active_bound if stretched.factor > 1.0 else None
    record: dict[str, Any] = {
        "label": label,
        "seed": seed,
        "airframe": airframe.name,
        "grid_path": path.tolist(),
        "waypoints_cells": waypoints_cells.tolist(),
        "waypoints_m": np.round(waypoints_m, 6).tolist(),
        "planned_length_cells": round(path_length(waypoints_cells), 6),
        "planned_length_m": round(path_length(waypoints_m), 6),
        "flown_length_m": round(metrics["flown_length_m"], 6),
        "duration_s": round(metrics["duration_s"], 6),
        "rmse_m": metrics["rmse_m"],
        "max_error_m": metrics["max_error_m"],
        "snap_cost": float(trajectory.snap_cost()),
        "peak_thrust_n": round(metrics["peak_thrust_n"], 6),
        "peak_tilt_deg": round(metrics["peak_tilt_deg"], 6),
        "reference_peak_body_rate": round(report.peak_body_rate, 6),
        "time_scale": round(stretched.factor, 6),
        "clearance_insertions": clear.insertions,
        "active_limit": active or _timing_limit(waypoints_m, config),
        "t": np.round(t, 6).tolist(),
        "reference": np.round(reference, 6).tolist(),
        "flown": np.round(flown, 6).tolist(),
    }
    return Flight(record, trajectory, result)


def fly_path(
    grid: GridMap,
    cells: object,
    config: FlightConfig | None = None,
    label: str = "path",
    seed: int | None = None,
) -> dict[str, Any]:
    """The ``flight.json`` record of flying the grid path ``cells`` (see :func:`fly`)."""
    return fly(grid, cells, config, label, seed).record


def paths_from_eval(grid: GridMap, eval_path: str | Path) -> list[tuple[str, int, np.ndarray]]:
    """(label, seed, cells) of every seed in an ``eval.json`` whose greedy rollout reached the
    goal; the file must describe the same map (shape, start, goal)."""
    eval_path = Path(eval_path)
    try:
        data = json.loads(eval_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(f"--path {eval_path}: not a readable eval.json ({exc})") from exc
    if not isinstance(data, dict) or not isinstance(data.get("seeds"), list):
        raise ConfigError(f"--path {eval_path}: expected an eval.json with a 'seeds' list")
    described = data.get("map", {})
    for key, value in (("shape", grid.shape), ("start", grid.start), ("goal", grid.goal)):
        if key in described and list(described[key]) != list(value):
            raise ConfigError(
                f"--path {eval_path}: its map {key} {described[key]} differs from the map "
                f"flown ({list(value)}); pass the map it was trained on"
            )
    label = str(data.get("variant", eval_path.parent.name or "eval"))
    found = []
    for i, entry in enumerate(data["seeds"]):
        if not isinstance(entry, dict) or "path" not in entry:
            raise ConfigError(f"--path {eval_path}: seeds[{i}] lacks a 'path'")
        if entry.get("success") or entry.get("outcome") == "goal":
            cells = as_cells(entry["path"], f"{eval_path} seeds[{i}].path")
            if tuple(cells[-1]) != grid.goal:
                raise ConfigError(
                    f"--path {eval_path}: seeds[{i}] is marked successful but its path ends at "
                    f"{tuple(cells[-1].tolist())}, not the goal {grid.goal}"
                )
            found.append((label, int(entry.get("seed", i)), cells))
    if not found:
        raise ConfigError(f"--path {eval_path}: no seed's greedy rollout reached the goal")
    return found


def _stem(record: dict[str, Any]) -> str:
    label = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in str(record["label"]))
    return label if record.get("seed") is None else f"{label}_seed{record['seed']}"


def write_exports(flight: Flight, folder: str | Path, config: FlightConfig) -> list[Path]:
    """Trajectory CSV, Crazyswarm polynomial CSV and QGroundControl missions (.plan, .waypoints)
    of one flight into ``folder``; the map's metric origin is put at the configured lat/lon/alt."""
    from uavnav.export.crazyswarm import write_crazyswarm_csv
    from uavnav.export.csv import write_trajectory_csv
    from uavnav.export.qgc import write_qgc_plan, write_qgc_wpl

    folder = Path(folder)
    stem = _stem(flight.record)
    traj = flight.trajectory
    origin = config.export_origin
    points = np.asarray(traj.waypoints, dtype=float)
    return [
        write_trajectory_csv(traj, folder / f"{stem}_trajectory.csv", config.export_rate_hz),
        write_crazyswarm_csv(folder / f"{stem}_crazyswarm.csv", traj.position, traj.yaw_spline),
        write_qgc_plan(folder / f"{stem}.plan", points, origin, cruise_speed=config.v_max),
        write_qgc_wpl(folder / f"{stem}.waypoints", points, origin),
    ]


def write_flight_folder(
    grid: GridMap, flights: list[Flight], folder: str | Path, config: FlightConfig
) -> Path:
    """``flight.json`` (atomically), the three figures and ``exports/`` of ``flights``."""
    from uavnav.flight.figures import flight_figures
    from uavnav.io import write_text

    folder = Path(folder)
    records = [f.record for f in flights]
    path = write_text(folder / "flight.json", json.dumps(records) + "\n")
    flight_figures(grid, records, folder)
    for flight in flights:
        write_exports(flight, folder / "exports", config)
    return path
