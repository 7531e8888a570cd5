"""``uavnav compare``: the paper's experiment on one map, flown and reported."""

from __future__ import annotations

import typer

from uavnav.cli.options import workers_option
from uavnav.learn.config import COMPARED_VARIANTS
from uavnav.maps import load_map


def compare(
    map_spec: str = typer.Argument("paper", metavar="MAP", help="Preset name or map file."),
    seeds: int | None = typer.Option(
        None, "--seeds", "-k", help="Seeds 0..K-1, shared by every learner [default: 3]."
    ),
    episodes: int | None = typer.Option(
        None, "--episodes", "-n", help="Training episodes per seed [default: 1500]."
    ),
    out: str = typer.Option("runs/compare", "--out", "-o", help="Run folder to write."),
    ablations: bool = typer.Option(
        False, "--ablations", help="Also run proposed without PER, without L2, without tie-break."
    ),
    variants: str | None = typer.Option(
        None,
        "--variants",
        help=f"Comma-separated learners to compare (default: {','.join(COMPARED_VARIANTS)}).",
    ),
    config: str | None = typer.Option(None, "--config", "-c", help="YAML file of config values."),
    set_: list[str] = typer.Option(
        [], "--set", help="Override a config field, e.g. --set learner.gamma=0.95 (repeatable)."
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
    from uavnav.compare import CompareConfig
    from uavnav.compare import compare as run_compare
    from uavnav.config import load_config, merged_into

    # Defaults ← --config ← --set ← the flags given on this command line.
    given = given_run_size(seeds, episodes)
    if variants is not None:
        given["variants"] = [v.strip() for v in variants.split(",") if v.strip()]
    if ablations:
        given["ablations"] = True
    cfg = merged_into(load_config(CompareConfig, config, set_), given)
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
