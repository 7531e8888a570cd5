"""``uavnav sweep``: learners × seeds × maps × hyperparameters, one results table."""

from __future__ import annotations

import json

import typer

from uavnav.cli import options
from uavnav.jobs.sweep import SweepBackend


def sweep(
    config: str = typer.Argument(..., metavar="CONFIG.yaml", help="Sweep YAML (see below)."),
    out: str = options.out_option("Sweep folder (rerun the command to resume)."),
    set_: list[str] = options.set_option(
        "TrainConfig", "learner.buffer_size=4096", ", for every cell"
    ),
    backend: SweepBackend = typer.Option(
        "local",
        "--backend",
        help="local (cells in worker processes, see --workers) or ray (Ray Tune trials; "
        "uavnav[ray]).",
    ),
    address: str | None = typer.Option(
        None, "--address", help="Ray cluster address (--backend ray; default: a local Ray)."
    ),
    force: bool = options.force_option("the sweep in --out (never a folder holding other files)"),
    progress: bool = options.progress_option(default=False, what=": one per cell, or one for all"),
    workers: int | None = options.workers_option("cells (--backend local)"),
) -> None:
    """Train every (variant, map, hyperparameter) cell for all seeds and write DIR/results.csv
    and DIR/results.png.

    CONFIG.yaml keys: variants: [...], seeds: [...], maps: [presets or files], grid:
    {learner.learning_rate: [...], ...}, episodes: N, set: [key=value, ...]. Finished cells
    (with eval.json) are skipped, so rerunning resumes.
    """
    from uavnav.errors import ConfigError
    from uavnav.jobs.sweep import load_sweep, run_sweep

    if workers is not None and backend != "local":
        raise ConfigError("--workers only applies to --backend local (Ray places its own trials)")
    cfg = load_sweep(config, set_)
    with options.resumable(out, rerun=True):
        rows = run_sweep(
            cfg,
            out,
            backend=backend,
            address=address,
            force=force,
            progress=progress,
            workers=options.workers_or_cores(workers) if backend == "local" else 1,
        )
    cells = len({r["cell"] for r in rows})
    greedy = sum(r["greedy_success"] for r in rows) / len(rows)
    typer.echo(
        json.dumps({"out": out, "cells": cells, "rows": len(rows), "greedy_success": greedy})
    )
