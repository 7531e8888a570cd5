"""A flight run folder (``uavnav fly``): the paths it reads from a training run's ``eval.json``,
and what it writes: ``flight.json``, its figures, the exports of every flight and, with trials,
``monte_carlo.json`` and its figure (docs/run-folder.md).

A job above the layers it joins: :mod:`uavnav.flight` flies, :mod:`uavnav.export` writes the
files a vehicle or ground station reads, :mod:`uavnav.report` draws.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from uavnav.errors import ConfigError, RunFolderError
from uavnav.export.crazyswarm import write_crazyswarm_parts
from uavnav.export.csv import write_trajectory_csv
from uavnav.export.qgc import write_qgc_plan, write_qgc_wpl
from uavnav.flight.mission import Flight, FlightConfig
from uavnav.io import write_text
from uavnav.maps.grid import GridMap
from uavnav.plan.waypoints import as_cells
from uavnav.records.eval_file import read_eval
from uavnav.records.flight_file import FlightRecord, write_fly_flights


def paths_from_eval(grid: GridMap, eval_path: str | Path) -> list[tuple[str, int, np.ndarray]]:
    """(label, seed, cells) of every seed in an ``eval.json`` whose greedy rollout reached the
    goal; the file must describe the same map (shape, start, goal)."""
    eval_path = Path(eval_path)
    try:
        data = read_eval(eval_path)
    except RunFolderError as exc:
        raise ConfigError(f"--path {eval_path}: not a readable eval.json ({exc})") from exc
    described = data.map or {}
    for key, value in (("shape", grid.shape), ("start", grid.start), ("goal", grid.goal)):
        if key in described and list(described[key]) != list(value):
            raise ConfigError(
                f"--path {eval_path}: its map {key} {described[key]} differs from the map "
                f"flown ({list(value)}); pass the map it was trained on"
            )
    found = []
    for i, entry in enumerate(data.seeds):
        if entry.success or entry.outcome == "goal":
            cells = as_cells(entry.path, f"{eval_path} seeds[{i}].path")
            if tuple(cells[-1]) != grid.goal:
                raise ConfigError(
                    f"--path {eval_path}: seeds[{i}] is marked successful but its path ends at "
                    f"{tuple(cells[-1].tolist())}, not the goal {grid.goal}"
                )
            found.append((data.variant, entry.seed, cells))
    if not found:
        raise ConfigError(f"--path {eval_path}: no seed's greedy rollout reached the goal")
    return found


def _stem(record: FlightRecord) -> str:
    label = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in str(record.label))
    return label if record.seed is None else f"{label}_seed{record.seed}"


def write_exports(flight: Flight, folder: str | Path, config: FlightConfig) -> list[Path]:
    """Trajectory CSV, Crazyswarm polynomial CSV and QGroundControl missions (.plan, .waypoints)
    of one flight into ``folder``; the map's metric origin is put at the configured lat/lon/alt."""
    folder = Path(folder)
    stem = _stem(flight.record)
    traj = flight.trajectory
    origin = config.export_origin
    points = np.asarray(traj.waypoints, dtype=float)
    return [
        write_trajectory_csv(traj, folder / f"{stem}_trajectory.csv", config.export_rate_hz),
        *write_crazyswarm_parts(folder / f"{stem}_crazyswarm.csv", traj.position, traj.yaw_spline),
        write_qgc_plan(folder / f"{stem}.plan", points, origin, cruise_speed=config.v_max),
        write_qgc_wpl(folder / f"{stem}.waypoints", points, origin),
    ]


def write_flight_folder(
    grid: GridMap,
    flights: list[Flight],
    folder: str | Path,
    config: FlightConfig,
    monte_carlo_runs: list[dict[str, Any]] | None = None,
) -> Path:
    """``flight.json`` (atomically), the three figures and ``exports/`` of ``flights``; with
    ``monte_carlo_runs``, ``monte_carlo.json`` (atomically) and ``monte_carlo.png`` too."""
    from uavnav.report.flight_figures import flight_figures, monte_carlo_figure

    folder = Path(folder)
    path = write_fly_flights(folder / "flight.json", [f.record for f in flights])
    flight_figures(grid, [f.record.to_json() for f in flights], folder)
    for flight in flights:
        write_exports(flight, folder / "exports", config)
    if monte_carlo_runs:
        write_text(folder / "monte_carlo.json", json.dumps(monte_carlo_runs) + "\n")
        monte_carlo_figure(grid, monte_carlo_runs, folder / "monte_carlo.png")
    return path
