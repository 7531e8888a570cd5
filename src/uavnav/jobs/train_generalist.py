"""``uavnav train-generalist``: a generalist (:mod:`uavnav.learn.generalist`) trained on its
bank of random maps into a run folder of kind ``generalist`` (docs/run-folder.md).
"""

from __future__ import annotations

from pathlib import Path

from uavnav.config.convert import to_dict
from uavnav.learn.bank import map_bank
from uavnav.learn.generalist import GeneralistConfig, observation_record
from uavnav.learn.train import make_train
from uavnav.maps.generate import generate_many
from uavnav.maps.held_out import HELD_OUT_SEED_BASE
from uavnav.run_folder import open_run_folder


def train_generalist(
    config: GeneralistConfig,
    out_dir: str | Path,
    *,
    force: bool = False,
    resume: bool = False,
    progress: bool = True,
    stop_after: int | None = None,
) -> Path:
    """Train ``config`` on its bank of random maps; write the run folder and return it.

    Files: ``config.yaml``, ``manifest.json`` (``"kind": "generalist"``, the observation
    encoding, versions), ``checkpoints/state.npz`` + ``progress.json``, ``metrics.csv`` (the
    columns of ``uavnav train``) and ``tb/``. ``stop_after`` ends early with a checkpoint, as a
    crash would (for resume tests).
    """
    from uavnav.learn.experiment import (
        metrics_rows,
        run_chunks,
        write_metrics_csv,
        write_tensorboard,
    )
    from uavnav.learn.memory import check_training_memory, network_input_size

    out = Path(out_dir)
    tcfg = config.train
    shape = config.maps.shape
    check_training_memory(  # before the folder is opened or any map generated
        tcfg,
        network_input_size(tcfg, shape),
        n_maps=config.train_maps,
        grid_shape=shape,
        evaluation=False,  # a generalist is evaluated later, on held-out maps
        generates_maps=True,
        prefix="train.",
    )
    extra = {
        "variant": tcfg.variant,
        "seeds": list(tcfg.seeds),
        "observation": observation_record(tcfg.observation, config.maps.shape),
        "train_map_seeds": [config.map_seeds.start, config.map_seeds.stop],
        "held_out_seed_base": HELD_OUT_SEED_BASE,
    }
    resumed = open_run_folder(
        out, to_dict(config), kind="generalist", force=force, resume=resume, extra=extra
    )
    grids = generate_many(config.maps, config.map_seeds)
    trainer = make_train(tcfg, map_bank(grids), grids[0].cell_size)
    state, _, _ = run_chunks(
        trainer,
        out / "checkpoints" / "state.npz",
        resume=resumed,
        progress=progress,
        stop_after=stop_after,
        label="generalist",
    )
    rows = metrics_rows(tcfg, state)
    write_metrics_csv(out / "metrics.csv", rows)
    write_tensorboard(out / "tb", rows)
    return out
