"""Flights on a fine grid (0.05 m cells): the defaults fly it, clear of the obstacle boxes, and a
passage narrower than twice the clearance is refused before any trajectory is solved."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uavnav.errors import ConfigError
from uavnav.flight.clear_path import clear_path, clear_waypoints, segment_clear
from uavnav.flight.mission import FlightConfig, fly
from uavnav.maps.grid import GridMap
from uavnav.plan.astar import astar
from uavnav.trajectory.safety import ClearanceMap, obstacle_distance

CELL = 0.05


def l_corridor(door: int | None = None) -> GridMap:
    """An L-shaped corridor 0.6 m wide and 0.6 m tall in 0.05 m cells; ``door`` cells wide
    across its first leg at 0.9 m when given."""
    occ = np.ones((40, 40, 12), bool)
    occ[2:14, 2:38, :] = False  # first leg, along y
    occ[2:38, 26:38, :] = False  # second leg, along x
    if door is not None:
        occ[2:14, 18:20, :] = True
        occ[8 - door // 2 : 8 - door // 2 + door, 18:20, :] = False
    return GridMap(occ, (7, 6, 6), (33, 31, 6), cell_size=(CELL,) * 3, name="l-corridor")


def test_the_defaults_fly_a_fine_grid_clear_of_the_boxes():
    grid = l_corridor()
    cells = astar(grid).cells
    # The fewest-moves path hugs the inner corner: its centres are half a cell from the wall.
    assert obstacle_distance(grid, grid.to_metric(cells)).min() == pytest.approx(CELL / 2)
    record = fly(grid, cells).record.to_json()
    clearance = FlightConfig().clearance
    assert record["min_clearance_m"] >= clearance
    assert not record["below_clearance"] and not record["collision"]
    flown = np.asarray(record["flown"])
    assert ClearanceMap(grid, clearance).distance(flown).min() >= clearance
    assert record["waypoints_cells"][0] == list(grid.start)
    assert record["waypoints_cells"][-1] == list(grid.goal)


def test_waypoint_segments_keep_the_clearance_exactly():
    grid = l_corridor()
    waypoints = grid.to_metric(clear_waypoints(grid, astar(grid).cells, 0.2))
    for a, b in itertools.pairwise(waypoints):
        assert segment_clear(grid, a, b, 0.2)
    moved = clear_path(grid, astar(grid).cells, 0.2)
    assert ClearanceMap(grid, 0.2).distance(grid.to_metric(moved)).min() >= 0.2


def test_a_door_narrower_than_twice_the_clearance_is_refused_with_what_it_allows():
    grid = l_corridor(door=6)  # 0.3 m: its cell centres keep at most 0.125 m
    cells = astar(grid).cells
    with pytest.raises(ConfigError, match=r"cannot be kept along the path at cells \d+–\d+") as e:
        fly(grid, cells)
    assert "keeps at most 0.125 m" in str(e.value) and "l-corridor" in str(e.value)
    assert len(clear_waypoints(grid, cells, 0.12)) >= 2  # what it allows, it flies


def test_a_start_next_to_a_wall_is_refused():
    grid = l_corridor().replace(start=(2, 6, 6))
    with pytest.raises(ConfigError, match=r"path's start \(2, 6, 6\).* 0\.025 m"):
        clear_waypoints(grid, astar(grid).cells, 0.2)
