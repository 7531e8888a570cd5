"""``uavnav compare``: the paper's experiment on one map, flown and reported."""

from __future__ import annotations

import typer

from uavnav.cli import options
from uavnav.config.describe import field_default
from uavnav.jobs.compare import CompareConfig
from uavnav.maps import load_map
from uavnav.run_folder import kept_as_found


def compare(
    map_spec: str = typer.Argument("paper", metavar="MAP", help="Preset name or map file."),
    seeds: int | None = options.seeds_option(
        len(field_default(CompareConfig, "seeds")), "shared by every learner"
    ),
    episodes: int | None = options.episodes_option(field_default(CompareConfig, "episodes")),
    out: str = options.out_option("Run folder to write.", "runs/compare"),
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
    config: str | None = options.config_option("CompareConfig", "compare"),
    set_: list[str] = options.set_option(
        "CompareConfig",
        "learner.l2=0.5",
        ": learner.KEY for every learner, after its preset; proposed.learner.KEY for one",
    ),
    generalist: str | None = typer.Option(
        None,
        "--generalist",
        help="A train-generalist folder: evaluate it on held-out maps and add it to the report.",
    ),
    resume: bool = options.resume_option(),
    force: bool = options.force_option(
        "a compare run in --out (never a folder holding other files)"
    ),
    progress: bool = options.progress_option(),
    workers: int | None = options.workers_option("learners"),
) -> None:
    """Train all learners with the same seeds, fly their greedy paths, write figures and report."""
    from uavnav.config import load_config
    from uavnav.jobs.compare import compare as run_compare

    given = options.given_run_size(seeds, episodes)
    if variants is not None:
        given["variants"] = [v.strip() for v in variants.split(",") if v.strip()]
    if ablations:
        given["ablations"] = True
    # Defaults ← each learner's preset ← --config ← --set ← the flags given on this line.
    cfg = load_config(CompareConfig, config, set_, given)
    grid = load_map(map_spec)
    with options.resumable(out), kept_as_found(out):
        folder = run_compare(
            grid,
            cfg,
            out,
            resume=resume,
            force=force,
            progress=progress,
            generalist=generalist,
            workers=options.workers_or_cores(workers),
        )
    typer.echo(f"wrote {folder}/report.md, {folder}/report.html, figures in {folder}/figures")
