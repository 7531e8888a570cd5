"""Scaling bench: the whole ``uavnav compare`` on 1 worker and on all cores, and training
steps/s of one learner at 1, 16 and 64 seeds.

1. ``uavnav compare paper --seeds 5 --episodes 2000 --workers W --no-progress`` as a
   subprocess into a temporary folder, for W = 1 and W = all cores (``--workers``), in the same
   run; prints each wall time and their ratio, and checks that both runs wrote the same
   eval.json and metrics.csv for every learner. The subprocesses get this shell's environment
   (the XLA flags of step 2 are not passed on).
2. Steps/s of ``make_train`` (``proposed``, the bench/train_speed.py workload) at 1, 16 and 64
   seeds under vmap, on one XLA thread: what one worker's core does with more seeds a step.

``--quick`` shortens both (300 episodes, 2 seeds; 1000 loop iterations). On a shared machine,
say so with the numbers: ``uptime``'s load is printed before and after each part.

Run: ``.venv/bin/python bench/scaling.py [--quick] [--workers N] [--skip-compare]
[--skip-seeds]``.
"""

from __future__ import annotations

import argparse
import filecmp
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The caller's environment, before step 2 puts XLA on one thread (the compare runs get this).
ENVIRONMENT = dict(os.environ)


def load() -> str:
    """The 1-, 5- and 15-minute load averages."""
    one, five, fifteen = os.getloadavg()
    return f"load {one:.2f} {five:.2f} {fifteen:.2f}"


def time_compare(workers: int, seeds: int, episodes: int, out: Path) -> float:
    """Wall seconds of one whole ``uavnav compare`` (training, flights, report)."""
    cmd = [sys.executable, "-c", "from uavnav.cli import main; main()", "compare", "paper"]
    cmd += ["--seeds", str(seeds), "--episodes", str(episodes), "--workers", str(workers)]
    cmd += ["--out", str(out), "--no-progress"]
    start = time.perf_counter()
    subprocess.run(cmd, check=True, env=ENVIRONMENT, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def same_results(a: Path, b: Path) -> bool:
    """Whether two compare folders hold the same eval.json and metrics.csv of every learner."""
    learners = sorted(p.name for p in (a / "train").iterdir())
    if learners != sorted(p.name for p in (b / "train").iterdir()):
        return False
    names = [f"{v}/{f}" for v in learners for f in ("eval.json", "metrics.csv")]
    _, mismatch, errors = filecmp.cmpfiles(a / "train", b / "train", names, shallow=False)
    return not mismatch and not errors


def main() -> None:
    from uavnav.workers import available_cores

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short version of both parts")
    parser.add_argument(
        "--workers", type=int, default=available_cores(), help="the many-worker run's count"
    )
    parser.add_argument("--seeds", type=int, help="compare's --seeds (default 5; quick 2)")
    parser.add_argument("--episodes", type=int, help="compare's --episodes (default 2000; 300)")
    parser.add_argument("--skip-compare", action="store_true", help="only part 2")
    parser.add_argument("--skip-seeds", action="store_true", help="only part 1")
    args = parser.parse_args()
    seeds = args.seeds or (2 if args.quick else 5)
    episodes = args.episodes or (300 if args.quick else 2000)

    print(f"{available_cores()} cores, {load()}")
    if not args.skip_compare:
        with tempfile.TemporaryDirectory(prefix="uavnav-scaling-") as tmp:
            walls = {}
            for workers in (1, args.workers):
                out = Path(tmp) / f"workers-{workers}"
                walls[workers] = time_compare(workers, seeds, episodes, out)
                print(
                    f"compare paper --seeds {seeds} --episodes {episodes} --workers {workers}: "
                    f"{walls[workers]:.1f} s ({load()})"
                )
            same = same_results(Path(tmp) / "workers-1", Path(tmp) / f"workers-{args.workers}")
            print(
                f"ratio {args.workers} workers / 1 worker: {walls[args.workers] / walls[1]:.2f}; "
                f"same eval.json and metrics.csv: {'yes' if same else 'NO'}"
            )
    if not args.skip_seeds:
        from uavnav.workers import SINGLE_THREAD_XLA

        # Before jax is first imported (train_speed imports it).
        os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {SINGLE_THREAD_XLA}".strip()
        sys.path.insert(0, str(Path(__file__).parent))
        from train_speed import time_uavnav

        iterations = 1000 if args.quick else 5000
        base = None
        print(f"make_train proposed, one XLA thread, {iterations} loop iterations, best of 3:")
        for n in (1, 16, 64):
            t = time_uavnav("proposed", n, iterations, repeats=3)
            base = base or t.steps_per_second
            print(
                f"  {n:>3} seeds: {t.steps_per_second:>9,.0f} env steps/s "
                f"(× {t.steps_per_second / base:.1f} of 1 seed; lockstep {t.lockstep:.2f}; "
                f"compile {t.compile_seconds:.1f} s; {load()})"
            )


if __name__ == "__main__":
    main()
