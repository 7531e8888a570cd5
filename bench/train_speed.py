"""Training-speed bench: uavnav's compiled DQN against Stable-Baselines3's DQN on the paper map.

Both learners use the same workload: the ``paper`` map (10×10×10), an MLP with hidden layers
(64, 64) (``proposed-plus`` computes Q with its value-iteration planner instead; the ``network``
column says which), batch 64, one gradient update per environment step, replay of 16384 transitions,
learning from step 256, a hard target copy every 250 updates, on the CPU.

- SB3: ``DQN("MlpPolicy", gymnasium.make("uavnav/Grid3D-v0", map="paper"))`` with those
  settings, timed over ``model.learn(total_timesteps=N)``. SB3 trains one seed per process, so
  16 seeds cost 16 times one seed: its aggregate rate is its one-seed rate.
- uavnav: ``make_train`` for the variants ``proposed`` (prioritized replay, tie-break, L2) and
  ``dqn-er`` (uniform replay), for 1 seed and for 16 seeds under ``vmap``. A first short
  ``advance`` (100 loop iterations) includes the XLA compile and is reported on its own; the
  rate is measured on a second ``advance`` of ``--iterations`` loop iterations, the way
  ``uavnav train`` drives a run (every seed at its own pace), counting the environment steps
  the seeds took (aggregate over seeds).

Env steps per second is the figure of merit; the ratio is uavnav / SB3, and ``× proposed`` is
each uavnav row against uavnav ``proposed`` at the same seed count (``proposed-plus``'s step
cost, whose budget is 1.5× proposed's, is the inverse of its ``× proposed``). By default both sides
run on one core: the process is pinned to one CPU before jax or torch start
(``os.sched_setaffinity``), torch on one thread, XLA's matrix products single-threaded. The pin
is what makes XLA one-threaded: XLA:CPU sizes its thread pool from the CPUs the process may use
when its client starts, and hands the independent operations of the training loop's body to
that pool; on a shared 2-core VM the hand-offs between two threads cost more than they saved
(docs/train-speed.md). ``--unpinned`` leaves the affinity alone (XLA's pool then has a thread
per CPU: the bench as it was before). ``--threads`` leaves everything at the libraries' defaults.
Timings are wall-clock; on a shared machine say so when reporting them.

Each side is timed ``--repeats`` times (3), each repeat continuing the same run, and its fastest
repeat is reported: on a shared or virtual machine the fastest repeat is the least disturbed.

Run: ``.venv/bin/python bench/train_speed.py [--sb3-steps 5000] [--iterations 5000] [--repeats 3]
[--unpinned | --threads]``.
Needs the ``bench`` extra: ``torch==2.13.0`` (CPU build) and ``stable-baselines3==2.9.2``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass

#: XLA's matrix products on one thread; must be in the environment before jax is first imported.
#: (This flag alone leaves XLA's thread pool at one thread per allowed CPU: see below.)
SINGLE_THREAD_XLA = "--xla_cpu_multi_thread_eigen=false"
if "--threads" not in sys.argv:
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {SINGLE_THREAD_XLA}".strip()
#: The one CPU both sides run on (the lowest the process may use), pinned before jax and torch
#: start: XLA:CPU sizes its thread pool from the CPUs allowed when its client starts, so the pin
#: gives it a pool of one thread.
ONE_CORE = min(os.sched_getaffinity(0))
PINNED = "--threads" not in sys.argv and "--unpinned" not in sys.argv
if PINNED:
    os.sched_setaffinity(0, {ONE_CORE})

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from uavnav.learn.bank import map_bank  # noqa: E402
from uavnav.learn.config import train_config  # noqa: E402
from uavnav.learn.initial_state import seed_keys  # noqa: E402
from uavnav.learn.train import make_train  # noqa: E402
from uavnav.maps import load_map  # noqa: E402

#: The shared workload (also uavnav's defaults; stated here so the two sides visibly agree).
HIDDEN = (64, 64)
BATCH = 64
BUFFER = 16384
LEARNING_STARTS = 256
TARGET_UPDATE = 250
LEARNING_RATE = 1e-3
GAMMA = 0.99


@dataclass(frozen=True)
class Timing:
    """One measured configuration."""

    label: str
    seeds: int
    env_steps: int
    seconds: float
    compile_seconds: float | None = None
    lockstep: float = 1.0
    """Env steps taken / (seeds × steps of the longest seed): under vmap every seed computes
    until the slowest one is done, so a seed that finished early still costs time."""
    network: str = f"MLP {HIDDEN}"
    """What computes Q: the MLP, or (proposed-plus) the value-iteration planner."""

    @property
    def steps_per_second(self) -> float:
        return self.env_steps / self.seconds


def time_sb3(steps: int, repeats: int = 1, seed: int = 0) -> Timing:
    """SB3 DQN on the Gymnasium face of the same MDP, one seed."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import DQN

    import uavnav  # noqa: F401  (registers uavnav/Grid3D-v0)

    env = gym.make("uavnav/Grid3D-v0", map="paper")
    model = DQN(
        "MlpPolicy",
        env,
        policy_kwargs={"net_arch": list(HIDDEN)},
        learning_rate=LEARNING_RATE,
        buffer_size=BUFFER,
        learning_starts=LEARNING_STARTS,
        batch_size=BATCH,
        gamma=GAMMA,
        train_freq=1,
        gradient_steps=1,
        target_update_interval=TARGET_UPDATE,
        device="cpu",
        seed=seed,
        verbose=0,
    )
    seconds = float("inf")
    for _ in range(repeats):  # each repeat continues the same model for another ``steps``
        start = time.perf_counter()
        model.learn(total_timesteps=steps, reset_num_timesteps=False)
        seconds = min(seconds, time.perf_counter() - start)
    env.close()
    return Timing(f"sb3 (torch {torch.get_num_threads()} threads)", 1, steps, seconds)


def time_uavnav(variant: str, n_seeds: int, iterations: int, repeats: int = 1) -> Timing:
    """uavnav's compiled learner as a training run drives it: one short ``advance`` (compile),
    then ``iterations`` loop iterations of every seed timed (no seed runs out of episodes, so
    this is the steady-state rate of a long run; only a run's last seeds ever wait)."""
    grid = load_map("paper")
    cfg = train_config(
        variant,
        episodes=100_000,
        seeds=list(range(n_seeds)),
        learner={
            "hidden": list(HIDDEN),
            "batch_size": BATCH,
            "buffer_size": BUFFER,
            "learning_starts": LEARNING_STARTS,
            "train_every": 1,
            "target_update": TARGET_UPDATE,
            "learning_rate": LEARNING_RATE,
            "gamma": GAMMA,
        },
    )
    trainer = make_train(cfg, map_bank(grid))
    start = time.perf_counter()
    state = jax.block_until_ready(trainer.init(seed_keys(cfg.seeds)))
    state = jax.block_until_ready(trainer.advance(state, jnp.int32(100)))
    compile_seconds = time.perf_counter() - start
    best = None
    for _ in range(repeats):  # each repeat continues the run for another ``iterations``
        before = np.asarray(state.total_steps)
        start = time.perf_counter()
        state = jax.block_until_ready(trainer.advance(state, jnp.int32(iterations)))
        seconds = time.perf_counter() - start
        if best is None or seconds < best[0]:
            best = (seconds, np.asarray(state.total_steps) - before)
    seconds, per_seed = best
    steps = int(per_seed.sum())
    lockstep = steps / (n_seeds * int(per_seed.max()))
    learner = cfg.learner
    network = (
        f"planner ({learner.plan_iterations} sweeps)"
        if learner.network == "planner"
        else f"MLP {tuple(learner.hidden)}"
    )
    return Timing(f"uavnav {variant}", n_seeds, steps, seconds, compile_seconds, lockstep, network)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sb3-steps", type=int, default=5000, help="SB3 env steps to time")
    parser.add_argument(
        "--iterations",
        type=int,
        default=5000,
        help="uavnav loop iterations to time (one environment step of every seed each)",
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 16], help="uavnav seed counts")
    parser.add_argument(
        "--variants",
        nargs="+",
        default=["proposed", "proposed-plus", "dqn-er"],
        help="uavnav learners",
    )
    parser.add_argument(
        "--skip-sb3", action="store_true", help="time uavnav only (no torch or SB3 needed)"
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="timed repeats of each side (continuing the same run); the fastest is reported",
    )
    parser.add_argument(
        "--threads", action="store_true", help="leave torch and XLA at their default threads"
    )
    parser.add_argument(
        "--unpinned",
        action="store_true",
        help="no pin to one CPU (XLA's thread pool then has a thread per CPU, as before)",
    )
    args = parser.parse_args()
    if not args.threads and not args.skip_sb3:
        import torch

        torch.set_num_threads(1)

    print(
        f"paper map, MLP {HIDDEN} unless the network column says otherwise, batch {BATCH}, "
        f"buffer {BUFFER}, 1 update/step, CPU "
        f"({os.cpu_count()} cores visible, jax {jax.__version__} on {jax.devices()[0].platform}, "
        f"XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}, CPUs allowed "
        f"{sorted(os.sched_getaffinity(0))}, load average {os.getloadavg()[0]:.2f})"
    )
    sb3 = None if args.skip_sb3 else time_sb3(args.sb3_steps, args.repeats)
    rows = [] if sb3 is None else [sb3]
    for variant in args.variants:
        for n in args.seeds:
            rows.append(time_uavnav(variant, n, args.iterations, args.repeats))
    proposed = {r.seeds: r for r in rows if r.label == "uavnav proposed"}

    print(
        f"{'learner':<28} {'network':<22} {'seeds':>5} {'env steps':>10} {'seconds':>8} "
        f"{'steps/s':>9} {'compile s':>9} {'lockstep':>8} {'× sb3':>7} {'× proposed':>10}"
    )
    for row in rows:
        compile_s = f"{row.compile_seconds:9.1f}" if row.compile_seconds is not None else " " * 9
        ratio = f"{row.steps_per_second / sb3.steps_per_second:7.2f}" if sb3 else " " * 7
        base = proposed.get(row.seeds) if row.label.startswith("uavnav") else None
        vs = f"{row.steps_per_second / base.steps_per_second:10.2f}" if base else " " * 10
        print(
            f"{row.label:<28} {row.network:<22} {row.seeds:>5} {row.env_steps:>10} "
            f"{row.seconds:>8.2f} {row.steps_per_second:>9.0f} {compile_s} "
            f"{row.lockstep:>8.2f} {ratio} {vs}"
        )
    print(
        "× sb3 = uavnav env steps/s (aggregate over its seeds) / SB3's one-seed rate; SB3 runs "
        "seeds one after another, so that is also its 16-seed aggregate. lockstep = share of "
        "the vmapped loop's seed-steps that were real env steps."
    )
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
