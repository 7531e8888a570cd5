"""``uavnav compare``: the paper's experiment on one map, flown and reported."""

from __future__ import annotations

import typer

from uavnav.cli.options import workers_option
from uavnav.compare import CompareConfig
from uavnav.config.describe import field_default
from uavnav.maps import load_map


def compare(
    map_spec: str = typer.Argument("paper", metavar="MAP", help="Preset name or map file."),
    seeds: int | None = typer.Option(
        None,
        "--seeds",
        "-k",
        help="Seeds 0..K-1, shared by every learner "
        f"[default: {len(field_default(CompareConfig, 'seeds'))}].",
    ),
    episodes: int | None = typer.Option(
        None,
        "--episodes",
        "-n",
        help=f"Training episodes per seed [default: {field_default(CompareConfig, 'episodes')}].",
    ),
    out: str = typer.Option("runs/compare", "--out", "-o", help="Run folder to write."),
    ablations: bool = typer.Option(
        False,
        "--ablations",
        help="Also run the ablations: proposed without PER, L2 or the tie-break, and "
        "proposed-plus without each switch it adds.",
    ),
    variants: str | None = typer.Option(
        None,
        "--variants",
        help="Comma-separated learners to compare "
        f"[default: {','.join(field_default(CompareConfig, 'variants'))}].",
    ),
    config: str | None = typer.Option(None, "--config", "-c", help="YAML file of config values."),
    set_: list[str] = typer.Option(
        [],
        "--set",
        help="Override a config field (repeatable): --set learner.l2=0.5 for every learner, "
        "after its preset; --set proposed.learner.l2=0 for one.",
    ),
    generalist: str | None = typer.Option(
        None,
        "--generalist",
        help="A train-generalist folder: evaluate it on held-out maps and add it to the report.",
    ),
    resume: bool = typer.Option(False, "--resume", help="Continue the interrupted run in --out."),
    force: bool = typer.Option(False, "--force", help="Overwrite an existing run in --out."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show progress bars."),
    workers: int | None = workers_option("learners"),
) -> None:
    """Train all learners with the same seeds, fly their greedy paths, write figures and report."""
    from uavnav.cli.options import given_run_size, resumable, workers_or_cores
    from uavnav.compare import compare as run_compare
    from uavnav.config import load_config

    given = given_run_size(seeds, episodes)
    if variants is not None:
        given["variants"] = [v.strip() for v in variants.split(",") if v.strip()]
    if ablations:
        given["ablations"] = True
    # Defaults ← each learner's preset ← --config ← --set ← the flags given on this line.
    cfg = load_config(CompareConfig, config, set_, given)
    grid = load_map(map_spec)
    with resumable(out):
        folder = run_compare(
            grid,
            cfg,
            out,
            resume=resume,
            force=force,
            progress=progress,
            generalist=generalist,
            workers=workers_or_cores(workers),
        )
    typer.echo(f"wrote {folder}/report.md, {folder}/report.html, figures in {folder}/figures")
