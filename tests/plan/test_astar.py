"""A* and the distance field against a plain breadth-first search."""

import numpy as np
import pytest
from plan_reference import bfs_steps, random_grid

from uavnav.errors import MapError, UnreachableGoalError
from uavnav.maps.grid import GridMap
from uavnav.maps.presets import paper
from uavnav.plan.astar import PlanResult, astar, distance_field


def test_steps_equal_bfs_on_random_maps():
    rng = np.random.default_rng(0)
    checked = 0
    while checked < 40:
        grid = random_grid(rng, density=rng.uniform(0.1, 0.35))
        reference = bfs_steps(grid.occupancy, grid.start)[grid.goal]
        if reference < 0:
            with pytest.raises(UnreachableGoalError, match="A\\* found no path"):
                astar(grid)
            continue
        result = astar(grid)
        assert result.steps == reference
        cells = result.cells
        assert tuple(cells[0]) == grid.start and tuple(cells[-1]) == grid.goal
        assert np.all(np.abs(np.diff(cells, axis=0)).sum(axis=1) == 1)  # unit axis moves
        assert not grid.occupancy[tuple(cells.T)].any()
        assert result.length == pytest.approx(result.steps)
        checked += 1


def test_unreachable_goal_raises():
    occ = np.zeros((5, 5, 3), dtype=bool)
    occ[2, :, :] = True  # a wall across the rows
    grid = GridMap(occ, start=(0, 0, 0), goal=(4, 4, 2))
    with pytest.raises(UnreachableGoalError, match="A\\* found no path"):
        astar(grid)


def test_paper_preset_hand_checked():
    result = astar(paper())
    # Manhattan distance from (1,1,1) to (8,8,5) is 18, and the preset leaves such a path open.
    assert result.steps == 18
    assert result.to_json()["steps"] == 18
    assert result.waypoints[0].tolist() == [1, 1, 1] and result.waypoints[-1].tolist() == [8, 8, 5]


def test_plan_result_json_and_immutability():
    cells = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 2, 0]])
    result = PlanResult("astar", cells, cells[[0, 1, 3]])
    assert result.steps == 3 and result.length == 3.0
    assert result.pruned_length == pytest.approx(1 + 2)
    assert result.to_json() == {
        "steps": 3,
        "length": 3.0,
        "waypoints": [[0, 0, 0], [1, 0, 0], [1, 2, 0]],
    }
    with pytest.raises(ValueError):
        result.cells[0, 0] = 5


def test_clearance_that_swallows_the_start_is_refused():
    occ = np.zeros((6, 6, 3), dtype=bool)
    occ[1, 0, 0] = True
    grid = GridMap(occ, start=(0, 0, 0), goal=(5, 5, 2))
    with pytest.raises(MapError, match="start \\(0, 0, 0\\) lies within the clearance"):
        astar(grid, clearance=1.0)


def test_clearance_keeps_the_path_away_from_obstacles():
    occ = np.zeros((7, 7, 1), dtype=bool)
    occ[3, 1:6, 0] = True  # a wall with gaps of width 1 at both ends
    grid = GridMap(occ, start=(0, 3, 0), goal=(6, 3, 0))
    assert astar(grid).steps == 12  # 3 cols to a gap, 6 rows through it, 3 cols back
    with pytest.raises(UnreachableGoalError, match="clearance"):
        astar(grid, clearance=1.0)  # the gaps are one cell wide


@pytest.mark.parametrize("seed", range(5))
def test_distance_field_equals_bfs(seed):
    rng = np.random.default_rng(100 + seed)
    grid = random_grid(rng, shape=(9, 10, 7), density=0.3)
    field = distance_field(grid.occupancy, np.array(grid.goal))
    assert np.array_equal(field, bfs_steps(grid.occupancy, grid.goal))
    assert field[grid.goal] == 0 and np.all(field[grid.occupancy] == -1)


def test_distance_field_rejects_bad_goal():
    occ = np.zeros((3, 3, 3), dtype=bool)
    occ[1, 1, 1] = True
    with pytest.raises(MapError, match="inside an obstacle"):
        distance_field(occ, (1, 1, 1))
    with pytest.raises(MapError, match="outside the grid"):
        distance_field(occ, (3, 0, 0))
    with pytest.raises(MapError, match="3 integers"):
        distance_field(occ, (0.5, 0, 0))
