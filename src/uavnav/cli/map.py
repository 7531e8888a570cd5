"""``uavnav map``: inspect maps."""

from __future__ import annotations

import json

import typer

from uavnav.maps import load_map

app = typer.Typer(help="Inspect and draw maps.", no_args_is_help=True)


@app.command("check")
def check(
    map_spec: str = typer.Argument(..., metavar="MAP", help="Preset name or map file."),
) -> None:
    """Validate a map and print size, density, free cells and reachability."""
    grid = load_map(map_spec)
    info = grid.describe()
    grid.require_reachable()
    info["reachable"] = True
    typer.echo(json.dumps(info, indent=2))
