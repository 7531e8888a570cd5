"""Training in chunks with checkpoints, and what a finished training leaves: metrics rows
(``metrics.csv``, TensorBoard), each seed's greedy roll-out and how much of it is learned.

The compiled trainer advances all seeds in chunks of episodes; after each chunk a checkpoint
may be written, so ``--resume`` continues a killed run from its last checkpoint and, because a
seed's run does not depend on where it was paused, ends with the same metrics as a run that was
never interrupted. The run folder itself is :mod:`uavnav.jobs.train_run`'s.
"""

from __future__ import annotations

import csv
import io
import shutil
import time
from collections.abc import Callable
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.io import write_text
from uavnav.learn.bank import map_bank
from uavnav.learn.checkpoint import load_state, save_state
from uavnav.learn.config import TrainConfig
from uavnav.learn.evaluate import greedy_rollout, policy_field
from uavnav.learn.initial_state import seed_keys
from uavnav.learn.state import TrainState, policy_params
from uavnav.learn.trainer import Trainer
from uavnav.maps.grid import GridMap
from uavnav.records.eval_file import DeltaProbe, GreedyEval, LearningVsRule, ProbeRollout
from uavnav.records.progress_file import PROGRESS_FILE, write_progress
from uavnav.run_folder import METRIC_COLUMNS

ROLLING_WINDOW = 100
#: Loop iterations (one environment step of every seed) between progress updates/checkpoints.
CHUNK_ITERATIONS = 2000


def rolling_success(success: np.ndarray, window: int = ROLLING_WINDOW) -> np.ndarray:
    """Mean of ``success`` over the last ``window`` episodes (fewer at the start)."""
    c = np.cumsum(np.concatenate([[0.0], success.astype(float)]))
    n = np.arange(1, len(success) + 1)
    lo = np.maximum(n - window, 0)
    return (c[n] - c[lo]) / (n - lo)


def metrics_rows(config: TrainConfig, state: TrainState) -> list[dict[str, object]]:
    """One dict per (seed, episode) with the columns of ``metrics.csv``."""
    m = jax.tree.map(np.asarray, state.metrics)
    rows: list[dict[str, object]] = []
    for i, seed in enumerate(config.seeds):
        rate = rolling_success(m.success[i])
        for e in range(config.episodes):
            rows.append(
                {
                    "variant": config.variant,
                    "seed": seed,
                    "episode": e + 1,
                    "reward": float(m.reward[i, e]),
                    "steps": int(m.steps[i, e]),
                    "loss": float(m.loss[i, e]),
                    "epsilon": float(m.epsilon[i, e]),
                    "success": int(m.success[i, e]),
                    "success_rate": float(rate[e]),
                    "mean_q": float(m.mean_q[i, e]),
                }
            )
    return rows


def write_metrics_csv(path: Path, rows: list[dict[str, object]]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=METRIC_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    write_text(path, buf.getvalue())


def write_tensorboard(folder: Path, rows: list[dict[str, object]]) -> None:
    """CleanRL-style tags, one event folder per seed (rewritten whole, so resume stays exact)."""
    from tensorboardX import SummaryWriter

    if folder.exists():
        shutil.rmtree(folder)
    by_seed: dict[object, list[dict[str, object]]] = {}
    for row in rows:
        by_seed.setdefault(row["seed"], []).append(row)
    tags = {
        "charts/episodic_return": "reward",
        "charts/episode_steps": "steps",
        "charts/epsilon": "epsilon",
        "charts/success_rate": "success_rate",
        "losses/td_loss": "loss",
        "losses/q_values": "mean_q",
    }
    for seed, seed_rows in by_seed.items():
        writer = SummaryWriter(str(folder / f"seed_{seed}"))
        for row in seed_rows:
            for tag, col in tags.items():
                value = float(row[col])  # type: ignore[arg-type]
                if np.isfinite(value):
                    writer.add_scalar(tag, value, int(row["episode"]))  # type: ignore[arg-type]
        writer.close()


def greedy_seeds(config: TrainConfig, state: TrainState, grid: GridMap) -> tuple[GreedyEval, ...]:
    """Each seed's greedy roll-out from the start and its greedy action field (eval.json's
    ``seeds``)."""
    seeds = []
    for i, seed in enumerate(config.seeds):
        params = jax.tree.map(lambda x, i=i: x[i], policy_params(state))
        field = policy_field(params, grid, config)
        roll = greedy_rollout(params, grid, config)
        seeds.append(
            GreedyEval(
                seed,
                roll.success,
                roll.steps,
                roll.outcome,
                np.asarray(roll.path),
                np.asarray(field),
            )
        )
    return tuple(seeds)


#: Tie-break δ values at which a trained tie-break learner is also rolled out greedily: 0 is the
#: network's argmax alone, large δ hands every decision to the rule.
DELTA_PROBES = (0.0, 0.5, 1.0, 5.0, 20.0)


def learning_vs_rule(config: TrainConfig, state: TrainState, grid: GridMap) -> LearningVsRule:
    """How much of a tie-break learner's greedy roll-out is learned, per seed.

    ``rule_agreement``: the share of its greedy moves (at its own δ) that equal the learning-free
    rule's (the valid neighbour nearest the goal); ``learned_only``: its roll-out at δ = 0, the
    network's argmax alone; ``delta_probe``: success and steps at each δ of
    :data:`DELTA_PROBES` (the same networks, evaluated only).
    """
    from uavnav.learn.rollout import greedy_rollouts
    from uavnav.mdp.core import OUTCOME_NAMES

    bank = map_bank(grid)

    def rolled(delta: float | None) -> list[dict[str, object]]:
        batch = greedy_rollouts(policy_params(state), bank, config, delta=delta)
        out = []
        for i, seed in enumerate(config.seeds):
            steps = int(batch.steps[i, 0])
            out.append(
                {
                    "seed": seed,
                    "success": OUTCOME_NAMES[int(batch.outcome[i, 0])] == "goal",
                    "steps": steps,
                    "rule_agreements": int(batch.rule_agreements[i, 0]),
                }
            )
        return out

    own = rolled(None)
    learned = rolled(0.0)
    return LearningVsRule(
        tiebreak_delta=config.learner.tiebreak_delta,
        rule_agreement=tuple(r["rule_agreements"] / max(r["steps"], 1) for r in own),  # type: ignore[operator]
        learned_only=tuple(ProbeRollout.from_json(r) for r in learned),
        delta_probe=tuple(
            DeltaProbe(d, tuple(ProbeRollout.from_json(r) for r in rolled(d))) for d in DELTA_PROBES
        ),
    )


def run_chunks(
    trainer: Trainer,
    ckpt: Path | None,
    *,
    resume: bool = False,
    progress: bool = True,
    stop_after: int | None = None,
    label: str | None = None,
    on_chunk: Callable[[int], object] | None = None,
) -> tuple[TrainState, float, int]:
    """Train every seed to the config's episode count in chunks of loop iterations.

    Seeds run at their own pace (only the last seeds' tail waits), a checkpoint is written to
    ``ckpt`` every ``checkpoint_every`` episodes of the slowest seed and at the end, and
    ``resume`` starts from that checkpoint. A chunk boundary never changes a seed's run, so a
    resumed run ends exactly where an uninterrupted one would. ``stop_after`` ends early (with
    a checkpoint) by raising KeyboardInterrupt, as a crash would. ``on_chunk(done)`` is called
    after every chunk with the episodes every seed has finished (a worker's progress report).
    Returns the final state, the seconds spent and the environment steps taken.
    """
    config = trainer.config
    keys = seed_keys(config.seeds)
    if resume and ckpt is not None and ckpt.is_file():  # the init's shapes only, not its work
        state = load_state(ckpt, jax.eval_shape(trainer.init, keys))
    else:
        state = trainer.init(keys)
    done = int(np.min(np.asarray(state.episode)))
    start = time.perf_counter()
    steps_before = int(np.sum(np.asarray(state.total_steps)))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        desc = label or config.variant
        bar = tqdm(total=config.episodes, initial=done, desc=desc, unit="ep", leave=False)
    checkpoint_at = (done // config.checkpoint_every + 1) * config.checkpoint_every
    while done < config.episodes:
        stopping = stop_after is not None and done < stop_after < config.episodes
        if stopping:  # every seed exactly to stop_after, then "crash"
            state = trainer.run_until(state, jnp.int32(stop_after))
        else:
            state = trainer.advance(state, jnp.int32(CHUNK_ITERATIONS))
        jax.block_until_ready(state)
        done = int(np.min(np.asarray(state.episode)))
        finished = done >= config.episodes
        if ckpt is not None and (done >= checkpoint_at or finished or stopping):
            save_state(ckpt, state)
            write_progress(ckpt.parent / PROGRESS_FILE.name, done)
            checkpoint_at = (done // config.checkpoint_every + 1) * config.checkpoint_every
        if on_chunk is not None:
            on_chunk(done)
        if bar is not None:
            elapsed = time.perf_counter() - start
            steps = int(np.sum(np.asarray(state.total_steps))) - steps_before
            succ = np.asarray(state.metrics.success)[:, max(0, done - ROLLING_WINDOW) : done]
            rate = f"{succ.mean():.0%}" if succ.size else "–"
            bar.set_postfix(steps_s=f"{steps / max(elapsed, 1e-9):,.0f}", success=rate)
            bar.update(done - bar.n)
        if stopping:
            if bar is not None:
                bar.close()
            raise KeyboardInterrupt(f"stopped after {done} episodes (stop_after)")
    if bar is not None:
        bar.close()
    steps = int(np.sum(np.asarray(state.total_steps))) - steps_before
    return state, time.perf_counter() - start, steps
