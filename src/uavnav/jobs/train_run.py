"""A one-map training run folder: config, manifest, checkpoints, metrics.csv, TensorBoard and
``eval.json`` (each seed's greedy roll-out beside the A* optimum it is scored against).

It sits above the learners and the planners, as a job of its own: :mod:`uavnav.learn` trains
and rolls out, :mod:`uavnav.plan` gives the reference, and this writes them together.
``uavnav train``, ``compare`` and ``sweep`` run it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uavnav.config.convert import to_dict
from uavnav.learn.bank import map_bank
from uavnav.learn.config import TrainConfig, learner_switches
from uavnav.learn.experiment import (
    greedy_seeds,
    learning_vs_rule,
    metrics_rows,
    run_chunks,
    write_metrics_csv,
    write_tensorboard,
)
from uavnav.learn.memory import check_training_memory, network_input_size
from uavnav.learn.state import TrainState
from uavnav.learn.train import make_train
from uavnav.maps.grid import GridMap
from uavnav.plan.astar import astar
from uavnav.records.eval_file import EvalFile, GreedyEval, write_eval
from uavnav.run_folder import open_run_folder


@dataclass(frozen=True)
class TrainOutcome:
    """What a finished run produced (also on disk)."""

    config: TrainConfig
    state: TrainState
    rows: list[dict[str, object]]
    evaluation: EvalFile
    seconds: float
    env_steps: int


def evaluate_seeds(config: TrainConfig, state: TrainState, grid: GridMap) -> EvalFile:
    """eval.json's record: each seed's greedy roll-out and greedy action field, the A* optimum
    and, for a tie-break learner, how much of its roll-out is learned."""
    sensing = config.sensor.kind != "none"
    return EvalFile(
        variant=config.variant,
        switches=learner_switches(config.learner),
        map=grid.describe(),
        astar_steps=astar(grid).steps,
        seeds=(sensing_seeds if sensing else greedy_seeds)(config, state, grid),
        sensor=to_dict(config.sensor) if sensing else None,
        learning_vs_rule=(
            learning_vs_rule(config, state, grid)
            if config.learner.tiebreak and not sensing
            else None
        ),
    )


def sensing_seeds(config: TrainConfig, state: TrainState, grid: GridMap) -> tuple[GreedyEval, ...]:
    """Each seed's greedy episode in the map seen through its sensor (the seed draws the noise):
    eval.json's ``seeds`` of a run with a sensor. No greedy action field: with a sensor the
    action at a cell depends on what was seen on the way there."""
    import jax

    from uavnav.learn.sensing import sensing_rollouts
    from uavnav.learn.state import policy_params
    from uavnav.mdp.core import OUTCOME_NAMES, env_params

    keys = jax.numpy.stack([jax.random.PRNGKey(s) for s in config.seeds])
    batch = sensing_rollouts(policy_params(state), env_params(grid), config, keys, grid.cell_size)
    seeds = []
    for i, seed in enumerate(config.seeds):
        steps = int(batch.steps[i])
        outcome = OUTCOME_NAMES[int(batch.outcome[i])]
        path = np.asarray(batch.paths[i, : steps + 1])
        seeds.append(GreedyEval(seed, outcome == "goal", steps, outcome, path, None))
    return tuple(seeds)


def train_run(
    grid: GridMap,
    config: TrainConfig,
    out: str | Path | None,
    *,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    stop_after: int | None = None,
    on_chunk: Callable[[int], object] | None = None,
) -> TrainOutcome:
    """Train ``config`` on ``grid``; write the run folder ``out`` (None: in memory only).

    ``stop_after`` ends the run early after that many episodes (a checkpoint is written), as a
    crash would; used by the resume tests. ``on_chunk``: see :func:`run_chunks`.
    """
    grid.require_reachable()
    # before the run folder is opened, so a refused config leaves nothing behind
    obs_size = network_input_size(config, grid.shape)
    check_training_memory(config, obs_size, grid_shape=grid.shape)
    out_dir = Path(out) if out is not None else None
    resumed = False
    if out_dir is not None:
        resumed = open_run_folder(
            out_dir,
            to_dict(config),
            kind="train",
            force=force,
            resume=resume,
            extra={
                "variant": config.variant,
                "switches": learner_switches(config.learner),
                "seeds": list(config.seeds),
                "map": grid.describe(),
            },
            grid=grid,
        )
        if not resumed:
            grid.save(out_dir / "map.npz")
    trainer = make_train(config, map_bank(grid), grid.cell_size)
    ckpt = out_dir / "checkpoints" / "state.npz" if out_dir is not None else None
    state, seconds, steps = run_chunks(
        trainer, ckpt, resume=resumed, progress=progress, stop_after=stop_after, on_chunk=on_chunk
    )
    rows = metrics_rows(config, state)
    evaluation = evaluate_seeds(config, state, grid)
    if out_dir is not None:
        write_metrics_csv(out_dir / "metrics.csv", rows)
        write_tensorboard(out_dir / "tb", rows)
        write_eval(out_dir / "eval.json", evaluation)
    return TrainOutcome(
        config=config,
        state=state,
        rows=rows,
        evaluation=evaluation,
        seconds=seconds,
        env_steps=steps,
    )
