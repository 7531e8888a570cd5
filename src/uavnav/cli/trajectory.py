"""``uavnav trajectory``: waypoints file → minimum-snap trajectory → CSV, Crazyswarm, QGC files.

It is the first half of ``uavnav fly`` (:func:`uavnav.flight.mission.smooth_waypoints`: the same
timing, yaw, clearance insertions with ``--map`` and feasibility stretching), so the waypoints
of a flight's ``flight.json`` give the polynomial that flight flew."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from uavnav.cli import options
from uavnav.errors import TrajectoryError
from uavnav.export.crazyswarm import MAX_DEGREE, MAX_PIECES, write_crazyswarm_csv
from uavnav.export.csv import write_trajectory_csv
from uavnav.export.qgc import write_qgc_plan, write_qgc_wpl
from uavnav.flight.mission import FlightConfig, smooth_waypoints
from uavnav.trajectory.min_snap import YawMode
from uavnav.trajectory.waypoints_file import read_waypoints

#: The defaults the help shows (the config's own; the loader applies them).
_FLIGHT = FlightConfig()


def trajectory(
    waypoints_file: Path = typer.Argument(
        ...,
        metavar="WAYPOINTS",
        help="x,y,z CSV or JSON (a flight.json: its first flight's pruned waypoints_m).",
    ),
    out: Path = options.out_option("Folder for the exports."),
    map_spec: str | None = typer.Option(
        None,
        "--map",
        help="Preset name or map file the waypoints lie in: midpoints are inserted until the "
        "trajectory keeps the clearance, as `uavnav fly` does [default: none, unchecked].",
    ),
    config: Path | None = options.config_option("FlightConfig", "flight"),
    overrides: list[str] = options.set_option(
        "FlightConfig",
        "export_origin.altitude_m=500",
        "; all but the simulated flight's (dt, substeps, gains, disturbance) apply here",
    ),
    v_max: float | None = typer.Option(
        None,
        "--v-max",
        help=f"Speed for the trapezoidal timing (m/s) [default: {_FLIGHT.v_max}, v_max].",
    ),
    a_max: float | None = typer.Option(
        None,
        "--a-max",
        help=f"Acceleration for the timing (m/s²) [default: {_FLIGHT.a_max}, a_max].",
    ),
    optimize: bool | None = typer.Option(
        None,
        "--optimize/--no-optimize",
        help="Redistribute segment times (total fixed) to lower the snap "
        f"[default: {_FLIGHT.optimize_timing}, optimize_timing].",
        show_default=False,
    ),
    yaw: YawMode | None = typer.Option(
        None,
        "--yaw",
        help=f"hold, or face the velocity [default: {_FLIGHT.yaw}, yaw].",
        show_default=False,
    ),
    rate: float | None = typer.Option(
        None,
        "--rate",
        help=f"Sampled CSV rate (Hz) [default: {_FLIGHT.export_rate_hz}, export_rate_hz].",
    ),
    lat: float | None = typer.Option(
        None,
        "--lat",
        help="Latitude of the metric origin (deg) "
        f"[default: {_FLIGHT.export_origin.latitude_deg}, export_origin.latitude_deg].",
    ),
    lon: float | None = typer.Option(
        None,
        "--lon",
        help="Longitude of the metric origin (deg) "
        f"[default: {_FLIGHT.export_origin.longitude_deg}, export_origin.longitude_deg].",
    ),
    alt: float | None = typer.Option(
        None,
        "--alt",
        help="Ellipsoidal height of the origin (m) "
        f"[default: {_FLIGHT.export_origin.altitude_m}, export_origin.altitude_m].",
    ),
    force: bool = options.force_option("existing export files in --out"),
) -> None:
    """Solve a minimum-snap trajectory through WAYPOINTS and write trajectory.csv,
    crazyswarm.csv, mission.waypoints and mission.plan into --out (x east, y north, z up).

    The first half of `uavnav fly`, with its FlightConfig (see `uavnav config flight`):
    timing, yaw, clearance (with --map), feasibility stretching, sampling rate and geographic
    origin; defaults ← --config ← --set ← the flags given.
    """
    settings = _settings(config, overrides, v_max, a_max, optimize, yaw, rate, lat, lon, alt)
    _write_exports(waypoints_file, out, map_spec, settings, force)


def _settings(
    config: Path | None,
    overrides: list[str],
    v_max: float | None,
    a_max: float | None,
    optimize: bool | None,
    yaw: YawMode | None,
    rate: float | None,
    lat: float | None,
    lon: float | None,
    alt: float | None,
) -> FlightConfig:
    """The FlightConfig of the defaults, --config, --set and the flags given, in that order."""
    from uavnav.config import load_config

    given: dict[str, Any] = {"v_max": v_max, "a_max": a_max, "export_rate_hz": rate}
    given |= {"yaw": yaw, "optimize_timing": optimize}
    given["export_origin"] = {"latitude_deg": lat, "longitude_deg": lon, "altitude_m": alt}
    return load_config(FlightConfig, config, overrides, options.given_flags(given))


def _write_exports(
    waypoints_file: Path, out: Path, map_spec: str | None, settings: FlightConfig, force: bool
) -> None:
    """Refuse what cannot be written, smooth the waypoints, write the four exports and print
    a summary of the trajectory (JSON)."""
    from uavnav.run_folder import check_writable, refuse_overwrite

    origin = settings.export_origin
    if out.exists() and not out.is_dir():
        raise TrajectoryError(f"--out {out} is a file; give a folder for the exports")
    check_writable(out, folder=True)
    names = ("trajectory.csv", "crazyswarm.csv", "mission.waypoints", "mission.plan")
    refuse_overwrite([out / name for name in names], force, inputs=[waypoints_file])
    grid = None
    if map_spec is not None:
        from uavnav.maps import load_map

        grid = load_map(map_spec)
    points = read_waypoints(waypoints_file)
    smoothed = smooth_waypoints(points, settings, grid)
    traj = smoothed.trajectory
    if traj.position.degree <= MAX_DEGREE and traj.position.n_segments > MAX_PIECES:
        raise TrajectoryError(
            f"{traj.position.n_segments} segments: a Crazyflie holds at most {MAX_PIECES} pieces "
            f"per uploaded trajectory (crazyswarm.csv); give at most {MAX_PIECES + 1} waypoints, "
            "or fly them with `uavnav fly`, whose exports split into parts"
        )
    written = [write_trajectory_csv(traj, out / "trajectory.csv", settings.export_rate_hz)]
    if traj.position.degree <= MAX_DEGREE:
        written.append(write_crazyswarm_csv(out / "crazyswarm.csv", traj.position, traj.yaw_spline))
    written.append(write_qgc_wpl(out / "mission.waypoints", traj.waypoints, origin))
    written.append(
        write_qgc_plan(out / "mission.plan", traj.waypoints, origin, cruise_speed=settings.v_max)
    )
    summary = {
        "segments": traj.position.n_segments,
        "duration_s": round(traj.duration, 6),
        "snap_cost": traj.snap_cost(),
        "time_scale": round(smoothed.stretched.factor, 6),
        "clearance_insertions": None if grid is None else smoothed.insertions,
        "files": [str(p) for p in written],
    }
    typer.echo(json.dumps(summary, indent=2))
