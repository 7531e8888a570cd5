"""Planning a flight through a long corridor on a fine grid: hundreds of waypoints at 0.05 m.

The map is a serpentine: ``--lanes`` parallel lanes 0.6 m wide and 3 m long, joined at
alternate ends, 2-cell walls, 1 m tall, 0.05 m cells (150 lanes: 2,102 × 84 × 20 = 3.5 M cells).
The grid path is the fewest-moves one (:func:`uavnav.plan.astar.grid_path`; A*'s own waypoint
pruning is not part of a flight), hugging the inner wall at every turn, so the flight's clearance
(0.2 m, the default) has to move it off the walls everywhere. Timed, taking turns
(:func:`timing.median_times`):

- ``plan_trajectory``: the whole planning of ``uavnav fly`` with the defaults (clear waypoints,
  minimum snap, clearance, feasibility);
- ``clear_waypoints``: its waypoint step, with pruning over pairs at most ``PRUNE_BAND`` cells
  apart along the path, beside the same step with the fewest-segment pruning over all pairs (the
  pruning before, ``band`` = the path's length), the peer here.

Run: ``.venv/bin/python bench/fine_flight.py [--lanes 60] [--repeats 1]``.
"""

from __future__ import annotations

import argparse
import time

import jax
import numpy as np

from timing import median_times
from uavnav.flight.clear_path import PRUNE_BAND, clear_path, clear_waypoints
from uavnav.flight.mission import FlightConfig, plan_trajectory
from uavnav.maps.grid import GridMap
from uavnav.plan.astar import grid_path
from uavnav.plan.line_of_sight import LineOfSight


def serpentine(lanes: int, cell: float = 0.05) -> GridMap:
    """Lanes 12 cells wide and 60 long between 2-cell walls, joined at alternate ends."""
    width, wall, length, height = 12, 2, 60, 20
    occ = np.zeros((lanes * (width + wall) + wall, length + 2 * width, height), bool)
    for k in range(lanes + 1):
        r0 = k * (width + wall)
        occ[r0 : r0 + wall] = True
        if 0 < k < lanes:
            gap = slice(-width, None) if k % 2 else slice(0, width)
            occ[r0 : r0 + wall, gap] = False
    last = (lanes - 1) * (width + wall) + wall + width // 2
    end_col = width // 2 if lanes % 2 == 0 else length + width + width // 2
    start = (wall + width // 2, width // 2, height // 2)
    return GridMap(occ, start, (last, end_col, height // 2), (cell,) * 3, name="serpentine")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lanes", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--no-peer", action="store_true", help="skip the all-pairs pruning")
    args = parser.parse_args()
    grid = serpentine(args.lanes)
    t0 = time.perf_counter()
    cells = grid_path(grid, LineOfSight(grid.occupancy))
    config = FlightConfig()
    print(
        f"map {grid.shape} = {grid.n_cells:,} cells of {grid.cell_size[0]} m; grid path "
        f"{len(cells)} cells ({time.perf_counter() - t0:.1f} s); clear path "
        f"{len(clear_path(grid, cells, config.clearance))} cells"
    )
    runs = {
        "plan_trajectory": lambda: plan_trajectory(grid, cells, config),
        "clear_waypoints": lambda: clear_waypoints(grid, cells, config.clearance),
    }
    if not args.no_peer:
        runs["all-pairs pruning"] = lambda: clear_waypoints(
            grid, cells, config.clearance, band=len(cells)
        )
    with jax.enable_x64(True):
        times = median_times(runs, args.repeats)
    planned = times["plan_trajectory"][2]
    print(
        f"plan_trajectory: {times['plan_trajectory'][0]:.2f} s wall, "
        f"{len(planned.waypoints_cells)} waypoints, {planned.insertions} clearance insertions, "
        f"{planned.trajectory.position.n_segments} spline segments, "
        f"{planned.trajectory.duration:.1f} s of flight"
    )
    ours = times["clear_waypoints"]
    print(f"clear_waypoints (band {PRUNE_BAND}): {ours[0]:.2f} s, {len(ours[2])} waypoints")
    if not args.no_peer:
        peer = times["all-pairs pruning"]
        print(
            f"clear_waypoints (all pairs): {peer[0]:.2f} s, {len(peer[2])} waypoints; "
            f"ratio {peer[0] / ours[0]:.1f}×"
        )


if __name__ == "__main__":
    main()
