"""``uavnav train``: one learner, many seeds, one run folder."""

from __future__ import annotations

import json

import typer

from uavnav.config.describe import field_default
from uavnav.learn.config import VARIANTS, TrainConfig, train_config
from uavnav.maps import load_map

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
    seeds: int | None = typer.Option(
        None,
        "--seeds",
        "-k",
        help="Number of seeds (0..K-1), run under vmap "
        f"[default: {len(field_default(TrainConfig, 'seeds'))}].",
    ),
    episodes: int | None = typer.Option(
        None,
        "--episodes",
        "-n",
        help=f"Episodes per seed [default: {field_default(TrainConfig, 'episodes')}].",
    ),
    out: str = typer.Option(..., "--out", "-o", help="Run folder to write."),
    config: str | None = typer.Option(None, "--config", "-c", help="YAML file of config values."),
    set_: list[str] = typer.Option(
        [],
        "--set",
        help="Override a config field, e.g. --set learner.l2=1e-3 (repeatable); learner "
        "values win over the variant's switches.",
    ),
    resume: bool = typer.Option(False, "--resume", help="Continue the killed run in --out."),
    force: bool = typer.Option(False, "--force", help="Overwrite an existing run in --out."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show a progress bar."),
) -> None:
    """Train one learner on MAP and write metrics.csv, eval.json, TensorBoard and checkpoints."""
    from uavnav.cli.options import given_run_size, resumable
    from uavnav.train_run import train_run

    # Defaults ← the variant's switches ← --config ← --set ← the flags given on this line.
    cfg = train_config(variant, config, set_, **given_run_size(seeds, episodes))
    grid = load_map(map_spec)
    with resumable(out):
        result = train_run(grid, cfg, out, resume=resume, force=force, progress=progress)
    summary = {
        "variant": cfg.variant,
        "seeds": list(cfg.seeds),
        "episodes": cfg.episodes,
        "env_steps": result.env_steps,
        "seconds": round(result.seconds, 2),
        "greedy_success": [s["success"] for s in result.evaluation["seeds"]],  # type: ignore[index]
        "greedy_steps": [s["steps"] for s in result.evaluation["seeds"]],  # type: ignore[index]
        "astar_steps": result.evaluation["astar_steps"],
        "out": out,
    }
    typer.echo(json.dumps(summary))
