"""``uavnav train-generalist`` and ``uavnav evaluate``: one policy for many maps, held-out tests."""

from __future__ import annotations

import json
from typing import Any

import typer

from uavnav.cli import options
from uavnav.learn.generalist import GeneralistConfig
from uavnav.run_folder import kept_as_found

#: The defaults the help shows (the config's own; the loader applies them).
_GENERALIST = GeneralistConfig()


def train_generalist(
    out: str = options.out_option("Run folder to write."),
    variant: str | None = typer.Option(
        None,
        "--variant",
        "-v",
        help=f"Learner preset [default: {_GENERALIST.train.variant}, or the --config value].",
    ),
    seeds: int | None = options.seeds_option(len(_GENERALIST.train.seeds)),
    episodes: int | None = options.episodes_option(_GENERALIST.train.episodes),
    train_maps: int | None = typer.Option(
        None,
        "--train-maps",
        help="Random training maps in the bank, train_maps "
        f"[default: {_GENERALIST.train_maps}, or the --config value].",
    ),
    config: str | None = options.config_option("GeneralistConfig", "generalist"),
    set_: list[str] = options.set_option(
        "GeneralistConfig",
        "maps.density=0.3 --set train.learner.learning_rate=3e-4",
        "; learner values win over the variant's switches",
    ),
    resume: bool = options.resume_option(),
    force: bool = options.force_option(
        "a generalist run in --out (never a folder holding other files)"
    ),
    progress: bool = options.progress_option(),
) -> None:
    """Train one learner on a bank of random maps with patch observations (local occupancy + goal
    vector), so that it can fly maps it has never seen.

    Training maps use seeds [map_seed_offset, map_seed_offset + maps); held-out maps for
    `uavnav evaluate` use seeds from 1,000,000 on. Writes config.yaml, manifest.json
    (kind "generalist"), metrics.csv, tb/ and checkpoints/.
    """
    from uavnav.jobs.train_generalist import train_generalist
    from uavnav.learn.generalist import generalist_config

    cfg = generalist_config(config, set_, **_train_fields(variant, seeds, episodes, train_maps))
    with options.resumable(out), kept_as_found(out):
        folder = train_generalist(cfg, out, force=force, resume=resume, progress=progress)
    typer.echo(
        json.dumps(
            {"out": str(folder), "episodes": cfg.train.episodes, "train_maps": cfg.train_maps}
        )
    )


def _train_fields(
    variant: str | None, seeds: int | None, episodes: int | None, train_maps: int | None
) -> dict[str, Any]:
    """The config fields the user gave on the command line; omitted options keep the defaults
    of :class:`~uavnav.learn.generalist.GeneralistConfig` (or the values of ``--config``)."""

    train: dict[str, Any] = options.given_run_size(seeds, episodes)
    if variant is not None:
        train["variant"] = variant
    fields: dict[str, Any] = {"train": train}
    if train_maps is not None:
        fields["train_maps"] = train_maps
    return fields


def evaluate(
    run_dir: str = typer.Argument(..., metavar="RUN_DIR", help="A train-generalist run folder."),
    maps: str | None = typer.Option(
        None,
        "--maps",
        help="Held-out maps: a folder, a glob or one map file (anything `uavnav map` reads; one "
        "roll-out set per file, all of one grid shape), or a RandomMapConfig YAML of random "
        "maps over the run's training maps (default: the training distribution, on unseen "
        "seeds).",
    ),
    set_: list[str] = options.set_option(
        "random held-out map",
        "'maps.shape=[20,20,10]' --set 'maps.structures=[cup,lid]'",
        ", over the run's training maps and the --maps YAML (the fields: the maps block of "
        "`uavnav config generalist`); for a run trained with a sensor also sensor.KEY=V and "
        "belief.KEY=V over the run's own (e.g. --set sensor.range_noise=0.05)",
    ),
    count: int = typer.Option(
        100, "--count", help="Number of random held-out maps (map files: all of them)."
    ),
    baseline: str | None = typer.Option(
        None, "--baseline", help="Another run folder (e.g. a one-map `uavnav train` run)."
    ),
    out: str = options.out_option("JSON file to write (figure: same stem .png)."),
    delta: float | None = typer.Option(
        None,
        "--delta",
        help="Tie-break δ at evaluation, for every learner that uses the tie-break (default: "
        "each learner's own; 'inf': the rule alone decides). Shows how much the learned Q "
        "decides.",
    ),
    force: bool = options.force_option("an existing FILE.json and FILE.png"),
) -> None:
    """Greedy success, collision and timeout rates and steps relative to A* on maps never seen in
    training; writes FILE.json and FILE.png.

    Rows: A*; the run's policy, plain and "+ visit memory" (among the tie-break's near-optimal
    actions, prefer the cell visited least in this episode), and both at δ 0, where the network
    alone decides; the same for an optional baseline
    run; and two references without learning, "rule only" (the valid neighbour nearest the
    goal) and "rule only + visit memory". rule_agreement is the share of moves in which the
    policy did what the rule alone would have done.
    """
    from pathlib import Path

    from uavnav.errors import RunFolderError
    from uavnav.jobs.held_out import evaluate_checkpoint, write_evaluation
    from uavnav.run_folder import refuse_overwrite

    json_out = Path(out)
    if json_out.suffix.lower() != ".json":
        raise RunFolderError(f"--out must name a .json file, got {out!r}")
    refuse_overwrite([json_out, json_out.with_suffix(".png")], force)
    sensing = [item for item in set_ if item.strip().startswith(("sensor.", "belief."))]
    rest = [item for item in set_ if item not in sensing]
    result = evaluate_checkpoint(
        run_dir,
        maps,
        count,
        baseline=baseline,
        delta=delta,
        map_overrides=rest,
        sensor_overrides=sensing,
    )
    json_path, png = write_evaluation(result, out)
    summary = {p["label"]: p["summary"] for p in result["policies"]}
    for s in summary.values():
        if s.get("ratio"):
            s["ratio"] = {k: v for k, v in s["ratio"].items() if k != "histogram"}
    typer.echo(json.dumps({"out": str(json_path), "figure": str(png), "summary": summary}))
