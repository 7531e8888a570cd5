"""Our A* and any-angle planners beside python-motion-planning's 3D A* and Theta*, same grids.

Run: ``.venv/bin/python bench/planners.py [--repeats N] [--pmp-repeats N]`` (needs the ``bench``
extra: ``python-motion-planning==2.1``). Maps: a seeded random 60×60×30 grid at 20 % voxel
density (redrawn with the next seed until the goal is reachable), and the ``city`` preset when
``uavnav.maps.presets.PRESETS`` has it. Times are the best of N runs, after one warm-up (pmp
compiles its collision checks with numba on first use). pmp's line of sight is a Bresenham walk,
which may pass diagonally between obstacles that meet at an edge; ours counts every cell a
segment touches, so the script also reports how many of pmp's Theta* segments our exact check
rejects.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from skimage.graph import MCP

from uavnav.maps.grid import GridMap
from uavnav.maps.presets import PRESETS, preset
from uavnav.plan.anyangle import anyangle
from uavnav.plan.astar import astar, grid_path
from uavnav.plan.line_of_sight import LineOfSight
from uavnav.plan.waypoints import path_length


def random_map(shape=(60, 60, 30), density=0.2, seed=0) -> GridMap:
    """Random voxels at ``density``, start and goal near opposite corners, redrawn with the next
    seed until the goal is reachable."""
    while True:
        occ = np.random.default_rng(seed).random(shape) < density
        start, goal = (0, 0, 0), tuple(s - 1 for s in shape)
        occ[start] = occ[goal] = False
        grid = GridMap(occ, start=start, goal=goal, name=f"random{shape} seed {seed}")
        if grid.reachable()[goal]:
            return grid
        seed += 1


def best_time(run: Callable[[], Any], repeats: int) -> tuple[float, float, Any]:
    """Best wall time and best CPU time (this process only) of ``repeats`` runs after one
    warm-up, and the last result. On a shared machine the CPU time is the steadier measure:
    every planner timed here runs on one thread."""
    result = run()
    wall = cpu = np.inf
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        result = run()
        wall = min(wall, time.perf_counter() - w0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu, result


def raw_mcp(grid: GridMap) -> np.ndarray:
    """scikit-image's MCP alone, exactly as our A* calls it (no pruning, no checks)."""
    search = MCP(np.where(grid.occupancy, np.inf, 1.0), fully_connected=False)
    search.find_costs([grid.start], [grid.goal])
    return np.array(search.traceback(grid.goal))


def pmp_plan(grid: GridMap, planner: str) -> list[tuple[int, ...]]:
    """Plan with python-motion-planning on the same occupancy (cell indices in and out)."""
    from python_motion_planning.common import TYPES, Grid
    from python_motion_planning.path_planner import AStar, ThetaStar

    type_map = np.where(grid.occupancy, TYPES.OBSTACLE, TYPES.FREE).astype(np.int8)
    world = Grid(bounds=[[0, s] for s in grid.shape], resolution=1.0, type_map=type_map)
    if planner == "astar":
        search = AStar(map_=world, start=grid.start, goal=grid.goal, diagonal=False)
    else:
        search = ThetaStar(map_=world, start=grid.start, goal=grid.goal)
    path, info = search.plan()
    if not info["success"]:
        raise RuntimeError(f"python-motion-planning {planner} found no path on {grid.name}")
    return [tuple(int(v) for v in p) for p in path]


def compare(grid: GridMap, repeats: int, pmp_repeats: int) -> None:
    print(
        f"\n== {grid.name}: shape {grid.shape}, density {grid.density:.3f}, "
        f"{grid.start} -> {grid.goal}"
    )
    t_mcp, c_mcp, mcp_path = best_time(lambda: raw_mcp(grid), repeats)
    t_search, c_search, _ = best_time(lambda: grid_path(grid, LineOfSight(grid.occupancy)), repeats)
    t_astar, c_astar, ours = best_time(lambda: astar(grid), repeats)
    t_any, c_any, ours_any = best_time(lambda: anyangle(grid), repeats)
    t_pa, c_pa, pmp_a = best_time(lambda: pmp_plan(grid, "astar"), pmp_repeats)
    t_pt, c_pt, pmp_t = best_time(lambda: pmp_plan(grid, "theta"), pmp_repeats)
    pmp_t = np.array(pmp_t)
    los = LineOfSight(grid.occupancy)
    rejected = int((~los.visible_cells(pmp_t[:-1], pmp_t[1:])).sum())

    rows = [
        ("skimage MCP (raw)", t_mcp, c_mcp, f"{len(mcp_path) - 1} steps"),
        ("uavnav A* search", t_search, c_search, "the path alone, like MCP and pmp A*"),
        (
            "uavnav astar+prune",
            t_astar,
            c_astar,
            f"{ours.steps} steps, pruned {ours.pruned_length:.3f} "
            f"({len(ours.waypoints)} waypoints)",
        ),
        ("pmp A* (6-conn)", t_pa, c_pa, f"{len(pmp_a) - 1} steps"),
        (
            "uavnav anyangle",
            t_any,
            c_any,
            f"length {ours_any.length:.3f} ({ours_any.steps} segments)",
        ),
        (
            "pmp Theta*",
            t_pt,
            c_pt,
            f"length {path_length(pmp_t):.3f} ({len(pmp_t) - 1} segments, "
            f"{rejected} rejected by our exact line of sight)",
        ),
    ]
    print(f"  {'':<20} {'wall ms':>9} {'cpu ms':>9}")
    for name, wall, cpu, what in rows:
        print(f"  {name:<20} {wall * 1e3:9.1f} {cpu * 1e3:9.1f}   {what}")
    for label, wall, cpu in (
        ("pmp A* / uavnav A* search (goal >= 50)", t_pa / t_search, c_pa / c_search),
        ("uavnav A* search / raw MCP (goal <= 1.5)", t_search / t_mcp, c_search / c_mcp),
        ("pmp A* / uavnav astar+prune", t_pa / t_astar, c_pa / c_astar),
        ("uavnav astar+prune / raw MCP", t_astar / t_mcp, c_astar / c_mcp),
        ("pmp Theta* / uavnav anyangle (goal >= 20)", t_pt / t_any, c_pt / c_any),
    ):
        print(f"  {label:<44} wall {wall:7.2f}   cpu {cpu:7.2f}")
    ratio = ours_any.length / path_length(pmp_t)
    print(f"  {'length uavnav anyangle / pmp Theta* (goal <= 1)':<44} {ratio:.4f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of our planners")
    parser.add_argument("--pmp-repeats", type=int, default=3, help="timed runs of pmp's")
    parser.add_argument("--seed", type=int, default=0, help="first seed of the random map")
    args = parser.parse_args()
    grids = [random_map(seed=args.seed)]
    if "city" in PRESETS:
        grids.append(preset("city"))
    for grid in grids:
        compare(grid, args.repeats, args.pmp_repeats)


if __name__ == "__main__":
    main()
