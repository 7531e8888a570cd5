"""Any-angle paths: valid, never longer than pruned A*, close to the exact optimum."""

import itertools

import numpy as np
import pytest
from plan_reference import (
    random_grid,
    segment_is_clear,
    theta_star_length,
    visibility_graph_length,
)

from uavnav.errors import MapError, UnreachableGoalError
from uavnav.maps.grid import GridMap
from uavnav.maps.presets import paper
from uavnav.plan.anyangle import anyangle
from uavnav.plan.astar import astar
from uavnav.plan.line_of_sight import LineOfSight


def test_never_longer_than_pruned_astar_and_never_shorter_than_a_straight_line():
    rng = np.random.default_rng(7)
    checked = 0
    while checked < 25:
        grid = random_grid(rng, shape=(14, 14, 8), density=rng.uniform(0.1, 0.35))
        try:
            reference = astar(grid)
        except UnreachableGoalError:
            with pytest.raises(UnreachableGoalError):
                anyangle(grid)
            continue
        result = anyangle(grid)
        straight = np.linalg.norm(np.subtract(grid.goal, grid.start))
        assert straight - 1e-9 <= result.length <= reference.pruned_length + 1e-9
        assert tuple(result.cells[0]) == grid.start and tuple(result.cells[-1]) == grid.goal
        assert result.steps == len(result.waypoints) - 1
        for a, b in itertools.pairwise(result.cells):
            assert segment_is_clear(grid.occupancy, a, b)
        checked += 1


def test_close_to_the_exact_cell_centre_optimum_on_small_maps():
    rng = np.random.default_rng(11)
    checked = 0
    while checked < 6:
        grid = random_grid(rng, shape=(8, 8, 5), density=0.25)
        try:
            result = anyangle(grid)
        except UnreachableGoalError:
            continue
        los = LineOfSight(grid.occupancy)
        optimum = visibility_graph_length(grid.occupancy, grid.start, grid.goal, los.visible_cells)
        assert optimum - 1e-9 <= result.length <= 1.05 * optimum
        checked += 1


def test_no_longer_than_theta_star_with_the_same_line_of_sight():
    rng = np.random.default_rng(123)
    checked = shorter = 0
    while checked < 8:
        grid = random_grid(rng, shape=(9, 9, 6), density=rng.uniform(0.1, 0.35))
        try:
            result = anyangle(grid)
        except UnreachableGoalError:
            continue
        los = LineOfSight(grid.occupancy)
        theta = theta_star_length(grid, lambda a, b, los=los: los.visible_cells([a], [b])[0])
        assert result.length <= theta + 1e-9
        shorter += result.length < theta - 1e-9
        checked += 1
    assert shorter > 0  # Theta* keeps grid-cell parents; string pulling goes further


def test_open_space_gives_the_straight_line():
    occ = np.zeros((10, 8, 6), dtype=bool)
    result = anyangle(GridMap(occ, start=(0, 1, 2), goal=(9, 6, 5)))
    assert result.waypoints.tolist() == [[0, 1, 2], [9, 6, 5]]
    assert result.length == pytest.approx(np.sqrt(81 + 25 + 9))


def test_paper_preset_beats_pruned_astar():
    grid = paper()
    result = anyangle(grid)
    assert result.length < astar(grid).pruned_length
    assert result.length >= 10.68  # the straight line from (1,1,1) to (8,8,5) is 10.68 cells


def test_clearance_is_kept():
    grid = paper()
    result = anyangle(grid, clearance=1.0)
    grown = LineOfSight(grid.occupancy, 1.0).blocked
    for a, b in itertools.pairwise(result.cells):
        assert segment_is_clear(grown, a, b)
    assert result.length >= anyangle(grid).length - 1e-9


def test_clearance_that_swallows_the_goal_is_refused():
    occ = np.zeros((6, 6, 3), dtype=bool)
    occ[5, 4, 2] = True
    grid = GridMap(occ, start=(0, 0, 0), goal=(5, 5, 2))
    with pytest.raises(MapError, match="goal \\(5, 5, 2\\) lies within the clearance"):
        anyangle(grid, clearance=1.0)
