"""``uavnav map``: check, draw and convert maps from any source (see :mod:`uavnav.maps.sources`)."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from uavnav.errors import MapError
from uavnav.maps import load_map
from uavnav.maps.grid import Cell, GridMap
from uavnav.runs import refuse_overwrite

app = typer.Typer(help="Check, draw and convert maps.", no_args_is_help=True)

MAP_HELP = "Preset name, .npz, .npy, image, ROS .yaml, map-spec .yaml or slice folder."
START_HELP = "Start cell r,c,a (needed by sources without one; overrides the others)."
GOAL_HELP = "Goal cell r,c,a (needed by sources without one; overrides the others)."


def parse_cell(text: str | None, option: str) -> Cell | None:
    """``"1,2,3"`` to a cell; anything else is an error naming the option."""
    if text is None:
        return None
    parts = [p.strip() for p in text.strip("()[] ").split(",")]
    try:
        values = [int(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3:
        raise MapError(
            f"{option} must be three integers row,col,altitude (e.g. 1,1,1), got {text!r}"
        )
    return (values[0], values[1], values[2])


def _load(map_spec: str, start: str | None, goal: str | None) -> GridMap:
    return load_map(map_spec, parse_cell(start, "--start"), parse_cell(goal, "--goal"))


@app.command("check")
def check(
    map_spec: str = typer.Argument(..., metavar="MAP", help=MAP_HELP),
    start: str | None = typer.Option(None, "--start", help=START_HELP),
    goal: str | None = typer.Option(None, "--goal", help=GOAL_HELP),
) -> None:
    """Validate a map and print size, density, free cells, reachability and the A* steps."""
    grid = _load(map_spec, start, goal)
    info = grid.describe()
    grid.require_reachable()
    info["reachable"] = True
    try:
        from uavnav.plan.astar import astar
    except ModuleNotFoundError as exc:
        if exc.name is None or not "uavnav.plan.astar".startswith(exc.name):
            raise
        typer.secho("note: uavnav.plan.astar is not installed; no A* steps", err=True)
        info["astar_steps"] = None
        info["astar_length"] = None
    else:
        result = astar(grid)
        info["astar_steps"] = int(result.steps)
        info["astar_length"] = round(float(result.length), 4)
    typer.echo(json.dumps(info, indent=2))


@app.command("show")
def show(
    map_spec: str = typer.Argument(..., metavar="MAP", help=MAP_HELP),
    out: Path = typer.Option(..., "--out", help="PNG file to write."),
    start: str | None = typer.Option(None, "--start", help=START_HELP),
    goal: str | None = typer.Option(None, "--goal", help=GOAL_HELP),
    elev: float = typer.Option(28.0, help="Camera elevation (degrees)."),
    azim: float = typer.Option(-58.0, help="Camera azimuth (degrees)."),
    force: bool = typer.Option(False, "--force", help="Replace existing output file."),
) -> None:
    """Draw the map in 3D: obstacles semi-transparent, start green, goal red."""
    if out.suffix.lower() != ".png":
        raise MapError(f"--out must name a .png file, got {str(out)!r}")
    refuse_overwrite([out], force)
    grid = _load(map_spec, start, goal)
    from uavnav.maps.figure import draw_map

    typer.echo(f"wrote {draw_map(grid, out, elev=elev, azim=azim)}")


@app.command("convert")
def convert(
    source: str = typer.Argument(..., metavar="SRC", help=MAP_HELP),
    out: Path = typer.Option(..., "--out", help="The .npz map to write."),
    start: str | None = typer.Option(None, "--start", help=START_HELP),
    goal: str | None = typer.Option(None, "--goal", help=GOAL_HELP),
    force: bool = typer.Option(False, "--force", help="Replace existing output file."),
) -> None:
    """Read any map source and write it in the public .npz format."""
    if out.suffix.lower() != ".npz":
        raise MapError(f"--out must name a .npz file, got {str(out)!r}")
    refuse_overwrite([out], force)
    grid = _load(source, start, goal)
    grid.save(out)
    info = grid.describe()
    info["reachable"] = bool(grid.reachable()[grid.goal])
    info["written"] = str(out)
    typer.echo(json.dumps(info, indent=2))
