"""``uavnav map``: check, draw and convert maps from any source (see :mod:`uavnav.maps.sources`)."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import typer

from uavnav.cli import options
from uavnav.errors import ConfigError, MapError, MapWarning
from uavnav.maps import load_map
from uavnav.maps.extras import INSTALL
from uavnav.maps.grid import Cell, GridMap
from uavnav.maps.voxelize import DEFAULT_CELL_SIZE_M, DEFAULT_UNKNOWN, VoxelConfig
from uavnav.run_folder import refuse_overwrite

app = typer.Typer(help="Check, draw and convert maps.", no_args_is_help=True)

MAP_HELP = (
    "Preset name, .npz, .npy, image, ROS .yaml, map-spec .yaml, slice folder, point cloud "
    f"(.ply .pcd .las .laz), mesh (.stl .obj .ply .glb) or OctoMap (.bt .ot); the last three "
    f"need {INSTALL} (except ascii/binary .pcd, .stl, .obj)."
)
START_HELP = "Start cell r,c,a (needed by sources without one; overrides the others)."
GOAL_HELP = "Goal cell r,c,a (needed by sources without one; overrides the others)."
START_M_HELP = "Start x,y,z in metres, mapped to the cell that holds it (instead of --start)."
GOAL_M_HELP = "Goal x,y,z in metres, mapped to the cell that holds it (instead of --goal)."
CELL_SIZE_HELP = (
    f"Cloud/mesh/OctoMap: cell edge in metres, S or Sx,Sy,Sz (default {DEFAULT_CELL_SIZE_M:g}; "
    "an OctoMap's resolution)."
)
BOUNDS_HELP = (
    "Cloud/mesh/OctoMap: xmin,ymin,zmin,xmax,ymax,zmax in metres (default: the data's "
    "bounding box); cell (i,j,k) covers [min + i*S, min + (i+1)*S)."
)
INFLATE_HELP = (
    "Cloud/mesh/OctoMap: the vehicle's radius R in metres; every cell whose box lies within R "
    "of an obstacle cell's box is blocked (any R > 0 blocks the cells touching an obstacle), so "
    "a vehicle of radius R anywhere in a free cell clears every obstacle."
)
GROUND_HELP = "Cloud/mesh/OctoMap: drop data below this height in metres (ground returns)."
UNKNOWN_HELP = (
    f"OctoMap: what its unknown (never scanned) space becomes, free or occupied (default "
    f"{DEFAULT_UNKNOWN}); a warning says how many cells it concerned."
)
SCALE_HELP = (
    "Cloud/mesh/OctoMap: the file's unit, mm, cm or m, or metres per unit as a number "
    "(default: metres); CAD exports and ROS meshes are often in mm or cm."
)


def parse_numbers(text: str | None, option: str, count: tuple[int, ...], what: str) -> tuple | None:
    """``"1,2.5,3"`` to floats (as many as one of ``count``); anything else names the option."""
    if text is None:
        return None
    parts = [p.strip() for p in text.strip("()[] ").split(",")]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) not in count:
        raise MapError(f"{option} must be {what}, got {text!r}")
    return values


def _voxels(
    cell_size: str | None,
    bounds: str | None,
    inflate: float | None,
    ground: float | None,
    scale: str | None,
    unknown: str | None = None,
) -> VoxelConfig:
    return VoxelConfig(
        scale=scale,
        unknown=unknown,
        cell_size=parse_numbers(cell_size, "--cell-size", (1, 3), "S or Sx,Sy,Sz (metres)"),
        bounds=parse_numbers(
            bounds, "--bounds", (6,), "six numbers xmin,ymin,zmin,xmax,ymax,zmax (metres)"
        ),
        inflate=inflate,
        ground=ground,
    )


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


def _load(
    map_spec: str,
    start: str | None,
    goal: str | None,
    start_m: str | None = None,
    goal_m: str | None = None,
    voxels: VoxelConfig | None = None,
) -> GridMap:
    """The map, its warnings (an open mesh) printed as ``warning:`` lines."""
    xyz = "three numbers x,y,z (metres)"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MapWarning)
        grid = load_map(
            map_spec,
            parse_cell(start, "--start"),
            parse_cell(goal, "--goal"),
            start_m=parse_numbers(start_m, "--start-m", (3,), xyz),  # type: ignore[arg-type]
            goal_m=parse_numbers(goal_m, "--goal-m", (3,), xyz),  # type: ignore[arg-type]
            voxels=voxels,
        )
    for warning in caught:
        if issubclass(warning.category, MapWarning):
            typer.secho(f"warning: {warning.message}", err=True, fg=typer.colors.YELLOW)
        else:
            warnings.showwarning(
                warning.message, warning.category, warning.filename, warning.lineno
            )
    return grid


@app.command("check")
def check(
    map_spec: str = typer.Argument(..., metavar="MAP", help=MAP_HELP),
    start: str | None = typer.Option(None, "--start", help=START_HELP),
    goal: str | None = typer.Option(None, "--goal", help=GOAL_HELP),
    start_m: str | None = typer.Option(None, "--start-m", help=START_M_HELP),
    goal_m: str | None = typer.Option(None, "--goal-m", help=GOAL_M_HELP),
    cell_size: str | None = typer.Option(None, "--cell-size", help=CELL_SIZE_HELP),
    bounds: str | None = typer.Option(None, "--bounds", help=BOUNDS_HELP),
    inflate: float | None = typer.Option(None, "--inflate", help=INFLATE_HELP),
    ground: float | None = typer.Option(None, "--ground", help=GROUND_HELP),
    scale: str | None = typer.Option(None, "--scale", help=SCALE_HELP),
    unknown: str | None = typer.Option(None, "--unknown", help=UNKNOWN_HELP),
) -> None:
    """Validate a map and print size, density, free cells, reachability and the A* steps."""
    grid = _load(
        map_spec,
        start,
        goal,
        start_m,
        goal_m,
        _voxels(cell_size, bounds, inflate, ground, scale, unknown),
    )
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
    out: Path = options.out_option("PNG file to write."),
    start: str | None = typer.Option(None, "--start", help=START_HELP),
    goal: str | None = typer.Option(None, "--goal", help=GOAL_HELP),
    start_m: str | None = typer.Option(None, "--start-m", help=START_M_HELP),
    goal_m: str | None = typer.Option(None, "--goal-m", help=GOAL_M_HELP),
    cell_size: str | None = typer.Option(None, "--cell-size", help=CELL_SIZE_HELP),
    bounds: str | None = typer.Option(None, "--bounds", help=BOUNDS_HELP),
    inflate: float | None = typer.Option(None, "--inflate", help=INFLATE_HELP),
    ground: float | None = typer.Option(None, "--ground", help=GROUND_HELP),
    scale: str | None = typer.Option(None, "--scale", help=SCALE_HELP),
    unknown: str | None = typer.Option(None, "--unknown", help=UNKNOWN_HELP),
    elev: float = typer.Option(28.0, help="Camera elevation (degrees)."),
    azim: float = typer.Option(-58.0, help="Camera azimuth (degrees)."),
    force: bool = options.force_option("the file --out names"),
) -> None:
    """Draw the map in 3D: obstacles semi-transparent, start green, goal red."""
    if out.suffix.lower() != ".png":
        raise MapError(f"--out must name a .png file, got {str(out)!r}")
    for option, angle in (("--elev", elev), ("--azim", azim)):
        if not math.isfinite(angle):  # matplotlib draws nothing at such a view, and says nothing
            raise ConfigError(f"{option} must be a finite angle in degrees, got {angle}")
    refuse_overwrite([out], force, inputs=[Path(map_spec)])
    grid = _load(
        map_spec,
        start,
        goal,
        start_m,
        goal_m,
        _voxels(cell_size, bounds, inflate, ground, scale, unknown),
    )
    from uavnav.report.map_figure import draw_map

    typer.echo(f"wrote {draw_map(grid, out, elev=elev, azim=azim)}")


@app.command("convert")
def convert(
    source: str = typer.Argument(..., metavar="SRC", help=MAP_HELP),
    out: Path = options.out_option("The .npz map to write."),
    start: str | None = typer.Option(None, "--start", help=START_HELP),
    goal: str | None = typer.Option(None, "--goal", help=GOAL_HELP),
    start_m: str | None = typer.Option(None, "--start-m", help=START_M_HELP),
    goal_m: str | None = typer.Option(None, "--goal-m", help=GOAL_M_HELP),
    cell_size: str | None = typer.Option(None, "--cell-size", help=CELL_SIZE_HELP),
    bounds: str | None = typer.Option(None, "--bounds", help=BOUNDS_HELP),
    inflate: float | None = typer.Option(None, "--inflate", help=INFLATE_HELP),
    ground: float | None = typer.Option(None, "--ground", help=GROUND_HELP),
    scale: str | None = typer.Option(None, "--scale", help=SCALE_HELP),
    unknown: str | None = typer.Option(None, "--unknown", help=UNKNOWN_HELP),
    force: bool = options.force_option("the file --out names"),
) -> None:
    """Read any map source and write it in the public .npz format, cell size and origin kept."""
    if out.suffix.lower() != ".npz":
        raise MapError(f"--out must name a .npz file, got {str(out)!r}")
    refuse_overwrite([out], force, inputs=[Path(source)])
    grid = _load(
        source,
        start,
        goal,
        start_m,
        goal_m,
        _voxels(cell_size, bounds, inflate, ground, scale, unknown),
    )
    grid.save(out)
    info = grid.describe()
    info["reachable"] = bool(grid.reachable()[grid.goal])
    info["written"] = str(out)
    typer.echo(json.dumps(info, indent=2))
