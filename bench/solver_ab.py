"""The converged planner's decision with two versions of the solver, interleaved in one process,
against A* in the same process.

One decision at 60×60×30 (or, ``--warehouse``, on the 487×187×39 warehouse of
``bench/learners_at_scale.py``; convolution, :func:`uavnav.learn.fixed_point.solve`, Q at the start
cell; jit-compiled) with the ``solve`` of the checkout's ``uavnav.learn.fixed_point`` and with
the ``solve`` of another copy of that file (``--old``, e.g. one taken with ``git show
<commit>:src/uavnav/learn/fixed_point.py``), each patched into :mod:`uavnav.learn.planner`
before tracing; the two and A* are timed in turn ``--repeats`` times per map, so load changes
hit all three alike. Per map the best and the median of the calls, medians over the maps, and
the ratios to A*. The two decisions must pick the same move.

Run: ``cd bench && PYTHONPATH=../src ../.venv/bin/python solver_ab.py --old OLD.py
[--warehouse --repeats 3]``.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import time

import jax
import jax.numpy as jnp

import uavnav.learn.fixed_point as fixed_point
import uavnav.learn.planner as planner
from fast_planner import TOLERANCE, learned_params
from learners_at_scale import warehouse
from uavnav.learn.planner import PlanSpec, mdp_params, q_map
from uavnav.maps.generate import RandomMapConfig, generate
from uavnav.mdp.core import MDPConfig
from uavnav.plan.astar import astar


def _module(path: str):
    spec = importlib.util.spec_from_file_location("fixed_point_old", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _decision(params, solve, args):
    """The jit-compiled decision with ``solve`` in the planner, traced now."""
    spec = PlanSpec(0.99, 10_000, True, 100.0, "converged", TOLERANCE)
    planner.solve = solve

    def decide(occ, goal, here):
        q = q_map(params, occ, goal, spec)
        return jnp.argmax(q[here[0], here[1], here[2]])

    fn = jax.jit(decide)
    fn(*args).block_until_ready()
    return fn


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, help="another fixed_point.py")
    parser.add_argument("--maps", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument(
        "--warehouse", action="store_true", help="the 487×187×39 warehouse, not 60×60×30 maps"
    )
    args = parser.parse_args()
    solvers = {"old": _module(args.old).solve, "new": fixed_point.solve}
    cfg = RandomMapConfig(
        shape=(60, 60, 30), density=0.05, structures=("cup", "lid", "gap1", "gap2")
    )
    if args.warehouse:
        grids = [warehouse()]
    else:
        grids = [generate(cfg, 2_000_000 + seed) for seed in range(args.maps)]
    cases = [
        (
            g,
            (
                jnp.asarray(g.occupancy),
                jnp.asarray(g.goal, jnp.int32),
                jnp.asarray(g.start, jnp.int32),
            ),
        )
        for g in grids
    ]
    print(f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for name, params in (("MDP", mdp_params(MDPConfig())), ("learned", learned_params())):
        fns = {k: _decision(params, solve, cases[0][1]) for k, solve in solvers.items()}
        planner.solve = fixed_point.solve
        per_map: dict[str, list[tuple[float, float]]] = {k: [] for k in (*fns, "A*")}
        for grid, call in cases:
            assert len({int(fn(*call)) for fn in fns.values()}) == 1, "the two solvers disagree"
            times: dict[str, list[float]] = {k: [] for k in per_map}
            for _ in range(args.repeats):
                for key, fn in fns.items():
                    start = time.perf_counter()
                    fn(*call).block_until_ready()
                    times[key].append(time.perf_counter() - start)
                start = time.perf_counter()
                astar(grid)
                times["A*"].append(time.perf_counter() - start)
            for key, t in times.items():
                per_map[key].append((min(t), statistics.median(t)))
        best = {k: statistics.median(b for b, _ in v) for k, v in per_map.items()}
        mid = {k: statistics.median(m for _, m in v) for k, v in per_map.items()}
        cells = "; ".join(f"{k} {1e3 * best[k]:.1f} / {1e3 * mid[k]:.1f} ms" for k in per_map)
        ratios = ", ".join(
            f"{k} {best[k] / best['A*']:.2f} / {mid[k] / mid['A*']:.2f}" for k in solvers
        )
        print(f"{name} (best / median): {cells}; / A*: {ratios}", flush=True)
    print(f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
