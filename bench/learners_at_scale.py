"""Learners on a 3.5 M-cell map: what ``train`` and ``train-generalist`` need, estimated and
measured.

The map (:func:`warehouse`) is 487 × 187 × 39 cells of 0.08 m (39 × 15 × 3.1 m): an outer
wall, cross walls every 60 rows with a doorway 20 cells wide at alternate ends, and seeded
clutter boxes; the start and goal lie at opposite ends and the goal is reachable.

``--estimate`` prints :func:`uavnav.learn.memory.training_memory_bytes` by part for each
learner (nothing trained). ``--measure NAME`` trains that learner for ``--episodes`` episodes
in a fresh interpreter and prints its peak RSS (``ru_maxrss``) beside the estimate.

Run: ``PYTHONPATH=src .venv/bin/python bench/learners_at_scale.py --estimate``.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np

from uavnav.maps.grid import GridMap

#: The shape of the map: 3,551,691 cells.
SHAPE = (487, 187, 39)
CELL_M = 0.08

#: The learners measured, as ``uavnav train`` overrides of ``--variant``.
LEARNERS: dict[str, tuple[str, tuple[str, ...]]] = {
    "proposed-coords": ("proposed", ()),
    "proposed-patch": ("proposed", ("observation.kind=patch",)),
    "proposed-onehot": ("proposed", ("observation.kind=onehot",)),
    "proposed-plus": ("proposed-plus", ()),
}


def warehouse(shape: tuple[int, int, int] = SHAPE, seed: int = 0) -> GridMap:
    """Walls, doorways and clutter on a fine grid (module docstring)."""
    rows, cols, alts = shape
    occ = np.zeros(shape, bool)
    occ[[0, -1]] = True
    occ[:, [0, -1]] = True
    for k, r in enumerate(range(60, rows - 20, 60)):
        occ[r : r + 2] = True
        door = slice(1, 21) if k % 2 else slice(cols - 21, cols - 1)
        occ[r : r + 2, door, : alts - 5] = False
    rng = np.random.default_rng(seed)
    for _ in range(400):
        r, c = rng.integers(3, rows - 8), rng.integers(3, cols - 8)
        h = rng.integers(3, alts - 3)
        occ[r : r + 5, c : c + 5, :h] = True
    start, goal = (3, 3, 2), (rows - 4, cols - 4, 2)
    occ[start] = occ[goal] = False
    grid = GridMap(occ, start, goal, (CELL_M,) * 3, name="warehouse")
    grid.require_reachable()
    return grid


def estimate(names: list[str]) -> None:
    from uavnav.learn.config import train_config
    from uavnav.learn.memory import (
        format_bytes,
        memory_limit_bytes,
        network_input_size,
        training_memory_bytes,
    )

    print(f"map {SHAPE} = {np.prod(SHAPE):,} cells; limit {format_bytes(memory_limit_bytes())}")
    for name in names:
        variant, overrides = LEARNERS[name]
        cfg = train_config(variant, overrides=list(overrides))
        parts = training_memory_bytes(cfg, network_input_size(cfg, SHAPE), grid_shape=SHAPE)
        shown = ", ".join(f"{k} {format_bytes(v)}" for k, v in parts.items() if v)
        print(f"{name}: {shown}")


def measure(name: str, episodes: int, map_file: Path, out: Path) -> None:
    """``uavnav train`` of one learner in this interpreter; prints the peak RSS."""
    from uavnav.jobs.train_run import train_run
    from uavnav.learn.config import train_config
    from uavnav.learn.memory import format_bytes, network_input_size, training_memory_bytes

    variant, overrides = LEARNERS[name]
    cfg = train_config(variant, overrides=[*overrides, "mdp.max_steps=50"], episodes=episodes)
    grid = GridMap.load(map_file)
    import jax.numpy as jnp

    jnp.zeros(1).block_until_ready()  # the runtime is up: what is measured is the run's
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    parts = training_memory_bytes(cfg, network_input_size(cfg, grid.shape), grid_shape=grid.shape)
    t0 = time.perf_counter()
    train_run(grid, cfg, out, progress=False, force=True)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(
        f"{name}: {episodes} episodes in {time.perf_counter() - t0:.0f} s; peak RSS "
        f"{format_bytes(peak)}, {format_bytes(peak - base)} over the {format_bytes(base)} of "
        f"the interpreter, jax and the map before; estimate {format_bytes(parts['total'])}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--estimate", action="store_true")
    parser.add_argument("--measure", choices=sorted(LEARNERS))
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--map", type=Path, default=Path("/tmp/warehouse.npz"))
    parser.add_argument("--out", type=Path, default=Path("/tmp/warehouse-run"))
    args = parser.parse_args()
    if not args.map.is_file():
        warehouse().save(args.map)
        print(f"wrote {args.map}")
    if args.estimate:
        estimate(list(LEARNERS))
    if args.measure:
        measure(args.measure, args.episodes, args.map, args.out)


if __name__ == "__main__":
    sys.exit(main())
