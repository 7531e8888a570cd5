"""``uavnav train``: one learner, many seeds, one run folder."""

from __future__ import annotations

import json

import typer

from uavnav.cli import options
from uavnav.config.describe import field_default
from uavnav.learn.config import VARIANTS, TrainConfig, train_config
from uavnav.maps import load_map
from uavnav.run_folder import kept_as_found

#: Listed under ``uavnav train --help`` one per line (``\b``: click keeps the lines as they are,
#: so no name is broken at a hyphen).
VARIANTS_EPILOG = "\b\nVariants:\n" + "\n".join(f"  {name}" for name in VARIANTS)


def train(
    map_spec: str = typer.Argument("paper", metavar="MAP", help="Preset name or map file."),
    variant: str | None = typer.Option(
        None,
        "--variant",
        "-v",
        help="Learner preset, one of the variants listed below "
        f"[default: {field_default(TrainConfig, 'variant')}, or the --config value].",
    ),
    seeds: int | None = options.seeds_option(len(field_default(TrainConfig, "seeds"))),
    episodes: int | None = options.episodes_option(field_default(TrainConfig, "episodes")),
    out: str = options.out_option("Run folder to write."),
    config: str | None = options.config_option("TrainConfig", "train"),
    set_: list[str] = options.set_option(
        "TrainConfig", "learner.l2=1e-3", "; learner values win over the variant's switches"
    ),
    resume: bool = options.resume_option(),
    force: bool = options.force_option("a train run in --out (never a folder holding other files)"),
    progress: bool = options.progress_option(),
) -> None:
    """Train one learner on MAP and write metrics.csv, eval.json, TensorBoard and checkpoints."""
    from uavnav.jobs.train_run import train_run

    # Defaults ← the variant's switches ← --config ← --set ← the flags given on this line; a
    # variant named over the --config file's replaces its switches there too, and says so.
    cfg = train_config(
        variant, config, set_, note=options.note, **options.given_run_size(seeds, episodes)
    )
    grid = load_map(map_spec)
    with options.resumable(out), kept_as_found(out):
        result = train_run(grid, cfg, out, resume=resume, force=force, progress=progress)
    summary = {
        "variant": cfg.variant,
        "seeds": list(cfg.seeds),
        "episodes": cfg.episodes,
        "env_steps": result.env_steps,
        "seconds": round(result.seconds, 2),
        "greedy_success": [s.success for s in result.evaluation.seeds],
        "greedy_steps": [s.steps for s in result.evaluation.seeds],
        "astar_steps": result.evaluation.astar_steps,
        "out": out,
    }
    typer.echo(json.dumps(summary))
