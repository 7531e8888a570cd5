"""``uavnav trajectory``: waypoints file → minimum-snap trajectory → CSV, Crazyswarm, QGC files."""

from __future__ import annotations

import json
from enum import Enum
from pathlib import Path

import typer

from uavnav.errors import TrajectoryError
from uavnav.export.crazyswarm import MAX_DEGREE, MAX_PIECES, write_crazyswarm_csv
from uavnav.export.csv import write_trajectory_csv
from uavnav.export.qgc import GeoOrigin, write_qgc_plan, write_qgc_wpl
from uavnav.trajectory.min_derivative import MinSnapTrajectory
from uavnav.trajectory.timing import optimize_durations, trapezoidal_durations
from uavnav.trajectory.waypoints_file import read_waypoints


class YawMode(str, Enum):
    """How the trajectory's yaw is chosen."""

    hold = "hold"
    velocity = "velocity"


def trajectory(
    waypoints_file: Path = typer.Argument(..., metavar="WAYPOINTS", help="x,y,z CSV or JSON."),
    out: Path = typer.Option(..., "--out", help="Folder for the exports."),
    v_max: float = typer.Option(2.0, "--v-max", help="Speed for the trapezoidal timing (m/s)."),
    a_max: float = typer.Option(2.0, "--a-max", help="Acceleration for the timing (m/s²)."),
    optimize: bool = typer.Option(
        False, "--optimize", help="Redistribute segment times (total fixed) to lower the snap."
    ),
    yaw: YawMode = typer.Option(YawMode.velocity, "--yaw", help="hold, or face the velocity."),
    rate: float = typer.Option(50.0, "--rate", help="Sampled CSV rate (Hz)."),
    lat: float = typer.Option(47.3977, "--lat", help="Latitude of the metric origin (deg)."),
    lon: float = typer.Option(8.5456, "--lon", help="Longitude of the metric origin (deg)."),
    alt: float = typer.Option(488.0, "--alt", help="Ellipsoidal height of the origin (m)."),
    force: bool = typer.Option(False, "--force", help="Replace existing export files in --out."),
) -> None:
    """Solve a minimum-snap trajectory through WAYPOINTS and write trajectory.csv,
    crazyswarm.csv, mission.waypoints and mission.plan into --out (x east, y north, z up)."""
    from uavnav.runs import refuse_overwrite

    origin = GeoOrigin(latitude_deg=lat, longitude_deg=lon, altitude_m=alt)
    if out.exists() and not out.is_dir():
        raise TrajectoryError(f"--out {out} is a file; give a folder for the exports")
    names = ("trajectory.csv", "crazyswarm.csv", "mission.waypoints", "mission.plan")
    refuse_overwrite([out / name for name in names], force)
    points = read_waypoints(waypoints_file)
    durations = trapezoidal_durations(points, v_max, a_max)
    if optimize:
        durations = optimize_durations(points, durations, total_fixed=True).durations
    traj = MinSnapTrajectory.through(points, durations, yaw=yaw.value)
    if traj.position.degree <= MAX_DEGREE and traj.position.n_segments > MAX_PIECES:
        raise TrajectoryError(
            f"{traj.position.n_segments} segments: a Crazyflie holds at most {MAX_PIECES} pieces "
            f"per uploaded trajectory (crazyswarm.csv); give at most {MAX_PIECES + 1} waypoints, "
            "or fly them with `uavnav fly`, whose exports split into parts"
        )
    written = [write_trajectory_csv(traj, out / "trajectory.csv", rate_hz=rate)]
    if traj.position.degree <= MAX_DEGREE:
        written.append(write_crazyswarm_csv(out / "crazyswarm.csv", traj.position, traj.yaw_spline))
    written.append(write_qgc_wpl(out / "mission.waypoints", traj.waypoints, origin))
    written.append(write_qgc_plan(out / "mission.plan", traj.waypoints, origin))
    summary = {
        "segments": traj.position.n_segments,
        "duration_s": round(traj.duration, 6),
        "snap_cost": traj.snap_cost(),
        "files": [str(p) for p in written],
    }
    typer.echo(json.dumps(summary, indent=2))
