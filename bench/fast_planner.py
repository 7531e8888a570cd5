"""Planner at scale: one greedy decision of value iteration solved to its fixed point, against
A* replanning and against the sweeps it replaces.

Per grid, in the same run (jit-compiled, on whatever device JAX has; the CPU by default):

- **converged**: ``plan_solver = "converged"`` (:mod:`uavnav.learn.fixed_point`: directional
  Gauss–Seidel passes from a lower bound until no value changes by more than 1e-4), the
  convolution, the solve and the read-out of Q at the start cell; the rounds it took;
- **jacobi**: synchronous sweeps without the (6, R, C, A) temporaries (a running max over six
  shifted arrays) in a ``while_loop`` to the same tolerance: how many sweeps converging takes;
- **sweeps**: the default planner with a fixed number of sweeps (80 at 20×20×10, 240 at
  60×60×30, as ``bench/decision_time.py``; not run at 3.5 M cells, where a path is thousands of
  moves long);
- **A***: :func:`uavnav.plan.astar.astar` from the start.

Maps: random detour maps at 20×20×10 and 60×60×30 (as ``bench/decision_time.py``) and the
487×187×39 warehouse of ``bench/learners_at_scale.py`` (3.5 M cells). Parameters: the MDP's
own rewards (:func:`uavnav.learn.planner.mdp_params`) and a trained planner's (the values of
docs/generalist.md: obstacle −115 with κ 0.3, goal +60 with κ 0.43, free +1.2 with κ 0.96,
off the grid −1). Best of ``--repeats`` per map, medians over maps, ratios to A*.

Run: ``PYTHONPATH=src .venv/bin/python bench/fast_planner.py [--maps 3] [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import statistics

import jax
import jax.numpy as jnp

from decision_time import best_of
from learners_at_scale import warehouse
from uavnav.learn.fixed_point import NO_MOVE, border_mask, solve
from uavnav.learn.planner import PlannerParams, PlanSpec, cell_terms, mdp_params, q_map
from uavnav.maps.generate import RandomMapConfig, generate
from uavnav.mdp.core import MDPConfig
from uavnav.plan.astar import astar

#: Tolerance of the converged solvers, in planner units (1e-4 with rewards of ±100).
TOLERANCE = 1e-6
#: Grid shapes and the default planner's sweeps there (None: not run).
CASES = (((20, 20, 10), 80), ((60, 60, 30), 240), ((487, 187, 39), None))


def learned_params() -> PlannerParams:
    """A trained planner's cell terms (module docstring), in planner units."""
    free, free_k = 0.012, math.log(0.96 / 0.04) / 10

    def logit(p: float) -> float:
        return math.log(p / (1 - p)) / 10 - free_k

    kernel = jnp.zeros((1, 1, 1, 3, 2), jnp.float32)
    kernel = kernel.at[0, 0, 0, 0].set(jnp.asarray([-1.15 - free, logit(0.3)]))
    kernel = kernel.at[0, 0, 0, 1].set(jnp.asarray([0.6 - free, logit(0.43)]))
    return PlannerParams(kernel, jnp.asarray([free, free_k], jnp.float32), jnp.float32(-0.01))


def jacobi(params: PlannerParams, occ: jax.Array, goal: jax.Array, spec: PlanSpec, cap: int):
    """V by synchronous sweeps from V = 0 to the tolerance (or ``cap`` sweeps), and the
    sweeps run."""
    reward, carry = cell_terms(params, occ, goal, spec)
    gain, border, stay = spec.gamma * carry, border_mask(occ.shape), spec.unit * params.stay
    padded_shape = tuple(n + 2 for n in occ.shape)

    def sweep(state):
        value, n, _ = state
        entry = jnp.full(padded_shape, NO_MOVE).at[1:-1, 1:-1, 1:-1].set(reward + gain * value)
        off = stay + spec.gamma * value if spec.stays else jnp.broadcast_to(stay, value.shape)
        new = jnp.where(border, off, NO_MOVE)
        r, c, a = occ.shape
        for dr, dc, da in ((2, 1, 1), (0, 1, 1), (1, 2, 1), (1, 0, 1), (1, 1, 2), (1, 1, 0)):
            new = jnp.maximum(new, entry[dr : dr + r, dc : dc + c, da : da + a])
        return new, n + 1, jnp.max(jnp.abs(new - value))

    def go_on(state):
        return (state[1] < cap) & (state[2] > spec.tolerance * spec.unit)

    start = (jnp.zeros(occ.shape, jnp.float32), jnp.int32(0), jnp.float32(jnp.inf))
    value, n, _ = jax.lax.while_loop(go_on, sweep, start)
    return value, n


def time_solvers(
    params: PlannerParams, grids: list, sweeps: int | None, repeats: int, jacobi_cap: int
) -> tuple[dict[str, float], dict[str, float]]:
    """Median over ``grids`` of the best decision time (s) of each solver, and of the rounds
    (converged) or sweeps (Jacobi) it ran."""
    base = PlanSpec(0.99, sweeps or 1, True, 100.0, "sweeps", TOLERANCE)
    conv = base._replace(solver="converged", iterations=10_000)

    def decide(occ, goal, here, spec):
        q = q_map(params, occ, goal, spec)
        return jnp.argmax(q[here[0], here[1], here[2]])

    def rounds(occ, goal):
        r, k = cell_terms(params, occ, goal, conv)
        stay, tolerance = conv.unit * params.stay, conv.tolerance * conv.unit
        return solve(r, k, stay, conv.gamma, conv.stays, tolerance, conv.iterations).rounds

    def jacobi_decision(occ, goal, here):
        return jacobi(params, occ, goal, base, jacobi_cap)[0][here[0], here[1], here[2]]

    runs = {
        "converged": jax.jit(functools.partial(decide, spec=conv)),
        "jacobi": jax.jit(jacobi_decision),
    }
    if sweeps is not None:
        runs["sweeps"] = jax.jit(functools.partial(decide, spec=base))
    count = {
        "converged": jax.jit(rounds),
        "jacobi": jax.jit(lambda o, g: jacobi(params, o, g, base, jacobi_cap)[1]),
    }
    times: dict[str, list[float]] = {k: [] for k in runs}
    counts: dict[str, list[int]] = {k: [] for k in count}
    for grid in grids:
        args = (
            jnp.asarray(grid.occupancy),
            jnp.asarray(grid.goal, jnp.int32),
            jnp.asarray(grid.start, jnp.int32),
        )
        for key, fn in runs.items():
            times[key].append(best_of(functools.partial(_ready, fn, *args), repeats))
        for key, fn in count.items():
            counts[key].append(int(fn(*args[:2])))
    return (
        {k: statistics.median(v) for k, v in times.items()},
        {k: statistics.median(v) for k, v in counts.items()},
    )


def _ready(fn, *args: object) -> None:
    fn(*args).block_until_ready()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", type=int, default=3, help="maps per random size (default 3)")
    parser.add_argument("--repeats", type=int, default=3, help="timings per map (default 3)")
    parser.add_argument("--jacobi-cap", type=int, default=5000, help="most Jacobi sweeps")
    parser.add_argument("--sizes", default="0,1,2", help="which CASES, by index (default all)")
    args = parser.parse_args()
    device = jax.devices()[0].device_kind
    print(f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())}; jax {jax.__version__} {device}")
    print(
        "| grid | parameters | converged (rounds) | Jacobi to tolerance (sweeps) | fixed sweeps "
        "| A* | converged / A* |\n|---|---|---|---|---|---|---|"
    )
    for shape, sweeps in (CASES[int(i)] for i in args.sizes.split(",")):
        if shape == (487, 187, 39):
            grids = [warehouse()]
        else:
            structures = ("cup", "lid", "gap1", "gap2")
            cfg = RandomMapConfig(shape=shape, density=0.05, structures=structures)
            grids = [generate(cfg, 2_000_000 + seed) for seed in range(args.maps)]
        a_star = statistics.median(
            best_of(functools.partial(astar, g), args.repeats) for g in grids
        )
        for name, params in (("MDP", mdp_params(MDPConfig())), ("learned", learned_params())):
            t, c = time_solvers(params, grids, sweeps, args.repeats, args.jacobi_cap)
            fixed = f"{1e3 * t['sweeps']:.1f} ms ({sweeps})" if "sweeps" in t else "—"
            print(
                f"| {'×'.join(map(str, shape))} | {name} | {1e3 * t['converged']:.1f} ms "
                f"({c['converged']:g}) | {1e3 * t['jacobi']:.1f} ms ({c['jacobi']:g}) | {fixed} "
                f"| {1e3 * a_star:.1f} ms | {t['converged'] / a_star:.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
