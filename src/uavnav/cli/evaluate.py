"""``uavnav train-generalist`` and ``uavnav evaluate``: one policy for many maps, held-out tests."""

from __future__ import annotations

import json

import typer


def train_generalist(
    out: str = typer.Option(..., "--out", "-o", help="Run folder to write."),
    variant: str = typer.Option("proposed", "--variant", "-v", help="Learner preset."),
    seeds: int = typer.Option(1, "--seeds", "-k", help="Number of seeds (0..K-1), run under vmap."),
    episodes: int = typer.Option(1500, "--episodes", "-n", help="Episodes per seed."),
    maps: int = typer.Option(512, "--maps", "-m", help="Random training maps in the bank."),
    config: str | None = typer.Option(
        None, "--config", "-c", help="YAML of GeneralistConfig values (maps, train_maps, train)."
    ),
    set_: list[str] = typer.Option(
        [],
        "--set",
        help="Override a field, e.g. --set maps.density=0.3 --set train.learner.lr=3e-4.",
    ),
    resume: bool = typer.Option(False, "--resume", help="Continue the killed run in --out."),
    force: bool = typer.Option(False, "--force", help="Overwrite an existing run in --out."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show a progress bar."),
) -> None:
    """Train one learner on a bank of random maps with patch observations (local occupancy + goal
    vector), so that it can fly maps it has never seen.

    Training maps use seeds [map_seed_offset, map_seed_offset + maps); held-out maps for
    `uavnav evaluate` use seeds from 1,000,000 on. Writes config.yaml, manifest.json
    (kind "generalist"), metrics.csv, tb/ and checkpoints/.
    """
    from uavnav.errors import ConfigError
    from uavnav.learn.generalize import generalist_config, train_generalist

    if seeds < 1:
        raise ConfigError(f"--seeds must be ≥ 1, got {seeds}")
    fields = {
        "train_maps": maps,
        "train": {"variant": variant, "episodes": episodes, "seeds": list(range(seeds))},
    }
    cfg = generalist_config(config, set_, **fields)
    folder = train_generalist(cfg, out, force=force, resume=resume, progress=progress)
    typer.echo(json.dumps({"out": str(folder), "episodes": episodes, "train_maps": maps}))


def evaluate(
    run_dir: str = typer.Argument(..., metavar="RUN_DIR", help="A train-generalist run folder."),
    maps: str | None = typer.Option(
        None,
        "--maps",
        help="Held-out map distribution: a RandomMapConfig YAML, or key=value overrides of the "
        "run's training maps such as 'shape=[20,20,10],density=0.2' (default: the training "
        "distribution, on unseen seeds).",
    ),
    count: int = typer.Option(100, "--count", "-n", help="Number of held-out maps."),
    baseline: str | None = typer.Option(
        None, "--baseline", help="Another run folder (e.g. a one-map `uavnav train` run)."
    ),
    out: str = typer.Option(
        ..., "--out", "-o", help="JSON file to write (figure: same stem .png)."
    ),
) -> None:
    """Greedy success, collision and timeout rates and steps relative to A* on maps never seen in
    training, for the run, A* and an optional baseline run; writes FILE.json and FILE.png."""
    from uavnav.learn.generalize import evaluate_checkpoint, write_evaluation

    result = evaluate_checkpoint(run_dir, maps, count, baseline=baseline)
    json_path, png = write_evaluation(result, out)
    summary = {p["label"]: p["summary"] for p in result["policies"]}
    for s in summary.values():
        if s.get("ratio"):
            s["ratio"] = {k: v for k, v in s["ratio"].items() if k != "histogram"}
    typer.echo(json.dumps({"out": str(json_path), "figure": str(png), "summary": summary}))
