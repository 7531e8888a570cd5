"""``uavnav plan``: the classical reference paths (A*, any-angle) of a map."""

from __future__ import annotations

import json

import typer

from uavnav.cli import options
from uavnav.maps import load_map
from uavnav.plan.anyangle import anyangle
from uavnav.plan.astar import astar
from uavnav.plan.config import PlanConfig, PlannerName

_PLAN = PlanConfig()


def plan(
    map_spec: str = typer.Argument(..., metavar="MAP", help="Preset name or map file."),
    planner: PlannerName | None = typer.Option(
        None,
        "--planner",
        help=f"astar: optimal 6-connected; anyangle: shortest segments [default: {_PLAN.planner}].",
    ),
    clearance: float | None = typer.Option(
        None,
        "--clearance",
        help="Keep cells and segments this far from obstacles (cells) "
        f"[default: {_PLAN.clearance}].",
    ),
    config: str | None = options.config_option("PlanConfig", "plan"),
    overrides: list[str] = options.set_option("PlanConfig", "clearance=0.5"),
    as_json: bool = typer.Option(
        False, "--json", help='Print {"steps", "length", "waypoints"} as JSON.'
    ),
) -> None:
    """Plan a reference path from the map's start to its goal and print it."""
    from uavnav.config import load_config

    flags = {"planner": planner, "clearance": clearance}
    settings = load_config(PlanConfig, config, overrides, options.given_flags(flags))
    grid = load_map(map_spec)
    run = astar if settings.planner == "astar" else anyangle
    result = run(grid, clearance=settings.clearance)
    if as_json:
        typer.echo(json.dumps(result.to_json()))
        return
    typer.echo(f"{result.planner} on {grid.name} {grid.shape}: {grid.start} → {grid.goal}")
    unit = "moves" if result.planner == "astar" else "segments"
    typer.echo(f"  steps    {result.steps} {unit}")
    typer.echo(f"  length   {result.length:.3f} cells (pruned {result.pruned_length:.3f})")
    typer.echo(f"  {len(result.waypoints)} waypoints: {result.waypoints.tolist()}")
