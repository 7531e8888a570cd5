"""``uavnav fly``: fly a planned or learned path on the quadrotor model and write a run folder."""

from __future__ import annotations

from pathlib import Path

import typer

from uavnav.config import load_config
from uavnav.errors import ConfigError
from uavnav.runs import open_run_folder


def fly(
    map_spec: str = typer.Argument(..., metavar="MAP", help="Preset name or map file."),
    path: str = typer.Option(
        "astar", "--path", help="astar, anyangle, or an eval.json (flies every successful seed)."
    ),
    out: Path = typer.Option(..., "--out", help="Run folder for flight.json, figures, exports."),
    config: Path | None = typer.Option(None, "--config", help="YAML file of FlightConfig fields."),
    overrides: list[str] = typer.Option(
        [], "--set", help="FlightConfig override, e.g. --set v_max=2 --set airframe=hummingbird."
    ),
    force: bool = typer.Option(
        False, "--force", help="Replace the flight in --out (only a folder a flight wrote)."
    ),
) -> None:
    """Prune, smooth (minimum snap), check and fly a path; write DIR/flight.json, figures and
    exports."""
    from uavnav.config import to_dict
    from uavnav.flight.mission import FlightConfig, paths_from_eval, write_flight_folder
    from uavnav.flight.mission import fly as fly_one
    from uavnav.maps import load_map

    settings = load_config(FlightConfig, config, overrides)
    grid = load_map(map_spec)
    if path in ("astar", "anyangle"):
        from uavnav.plan.anyangle import anyangle
        from uavnav.plan.astar import astar

        plan = (astar if path == "astar" else anyangle)(grid)
        jobs = [(plan.planner, None, plan.cells)]
    elif path.endswith(".json"):
        jobs = paths_from_eval(grid, path)
    else:
        raise ConfigError(f"--path must be astar, anyangle or an eval.json file, got {path!r}")
    open_run_folder(
        out,
        to_dict(settings),
        kind="flight",
        force=force,
        extra={"map": grid.describe(), "path": path},
        grid=grid,
        resumable=False,
    )
    flights = []
    for label, seed, cells in jobs:
        flight = fly_one(grid, cells, settings, label=label, seed=seed)
        flights.append(flight)
        r = flight.record
        typer.echo(
            f"{label}{'' if seed is None else f' seed {seed}'}: {r['duration_s']:.2f} s, "
            f"{r['flown_length_m']:.2f} m flown, RMSE {100 * r['rmse_m']:.3f} cm, "
            f"max {100 * r['max_error_m']:.3f} cm, active limit {r['active_limit']}"
        )
    written = write_flight_folder(grid, flights, out, settings)
    typer.echo(f"wrote {written} ({len(flights)} flight(s)), figures and exports/")
