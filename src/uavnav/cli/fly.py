"""``uavnav fly``: fly a planned or learned path on the quadrotor model and write a run folder."""

from __future__ import annotations

from pathlib import Path
from typing import get_args

import typer

from uavnav.cli import options
from uavnav.config import load_config
from uavnav.errors import ConfigError
from uavnav.plan.config import PlannerName
from uavnav.runs import check_run_folder, open_run_folder


def fly(
    map_spec: str = typer.Argument(..., metavar="MAP", help="Preset name or map file."),
    path: str = typer.Option(
        "astar",
        "--path",
        help=f"{', '.join(get_args(PlannerName))}, or an eval.json (flies every successful seed).",
    ),
    out: Path = options.out_option("Run folder for flight.json, figures, exports."),
    config: Path | None = options.config_option("FlightConfig", "flight"),
    overrides: list[str] = options.set_option("FlightConfig", "v_max=2 --set airframe=hummingbird"),
    force: bool = options.force_option("the flight in --out (only a folder a flight wrote)"),
    trials: int = typer.Option(
        0,
        "--trials",
        min=0,
        help="Also fly N seeded draws of the disturbance (seeds disturbance.seed …) per path: "
        "DIR/monte_carlo.json and monte_carlo.png.",
    ),
) -> None:
    """Prune, smooth (minimum snap), check and fly a path; write DIR/flight.json, figures and
    exports."""
    from uavnav.config.convert import to_dict
    from uavnav.flight.mission import FlightConfig, monte_carlo
    from uavnav.flight.mission import fly as fly_one
    from uavnav.flight_folder import paths_from_eval, write_flight_folder
    from uavnav.maps import load_map

    settings = load_config(FlightConfig, config, overrides)
    # Every refusal before the work, and the folder opened only after it: a flight refused on
    # the way (a clearance the map cannot give) leaves --out as it was, --force or not.
    check_run_folder(out, to_dict(settings), kind="flight", force=force, resumable=False)
    grid = load_map(map_spec)
    if path in get_args(PlannerName):
        from uavnav.plan.anyangle import anyangle
        from uavnav.plan.astar import astar

        plan = (astar if path == "astar" else anyangle)(grid)
        jobs = [(plan.planner, None, plan.cells)]
    elif path.endswith(".json"):
        jobs = paths_from_eval(grid, path)
    else:
        planners = ", ".join(get_args(PlannerName))
        raise ConfigError(f"--path must be {planners} or an eval.json file, got {path!r}")
    flights, runs = [], []
    for label, seed, cells in jobs:
        flight = fly_one(grid, cells, settings, label=label, seed=seed)
        flights.append(flight)
        r = flight.record
        name = f"{label}{'' if seed is None else f' seed {seed}'}"
        closest = "n/a" if r["min_clearance_m"] is None else f"{r['min_clearance_m']:.3f} m"
        mark = " BELOW CLEARANCE" if r["below_clearance"] else ""
        mark = " COLLISION" if r["collision"] else mark
        typer.echo(
            f"{name}: {r['duration_s']:.2f} s, "
            f"{r['flown_length_m']:.2f} m flown, RMSE {100 * r['rmse_m']:.3f} cm, "
            f"max {100 * r['max_error_m']:.3f} cm, min clearance {closest} "
            f"(configured {r['clearance_m']} m){mark}, active limit {r['active_limit']}"
        )
        if trials:
            mc = monte_carlo(grid, cells, settings, trials, label=label, seed=seed)
            runs.append(mc)
            typer.echo(
                f"{name}: {mc['trials']} trials, "
                f"collision rate {100 * mc['collision_rate']:.1f} %, "
                f"below clearance {100 * mc['below_clearance_rate']:.1f} %, RMSE p50/p95 "
                f"{100 * mc['rmse_m']['p50']:.2f}/{100 * mc['rmse_m']['p95']:.2f} cm, "
                f"max error p95 {100 * mc['max_error_m']['p95']:.2f} cm, min clearance "
                f"{_fmt_m(mc['min_clearance_m']['min'])}"
            )
    open_run_folder(
        out,
        to_dict(settings),
        kind="flight",
        force=force,
        extra={"map": grid.describe(), "path": path},
        grid=grid,
        resumable=False,
    )
    written = write_flight_folder(grid, flights, out, settings, runs)
    extra = ", monte_carlo.json and .png" if runs else ""
    typer.echo(f"wrote {written} ({len(flights)} flight(s)), figures{extra} and exports/")


def _fmt_m(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3f} m"
