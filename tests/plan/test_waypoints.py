"""Waypoint truncation: valid segments, truly fewest waypoints, and the small helpers."""

import itertools

import numpy as np
import pytest
from plan_reference import random_grid, segment_is_clear

from uavnav.errors import PathError, UnreachableGoalError
from uavnav.plan.astar import astar
from uavnav.plan.line_of_sight import LineOfSight
from uavnav.plan.waypoints import (
    merge_duplicates,
    path_length,
    prune_waypoints,
    shortest_subsequence,
    shortest_subsequence_below,
)


def reachable_grids(seed: int, count: int, shape=(10, 10, 6), density=0.25):
    rng = np.random.default_rng(seed)
    while count:
        grid = random_grid(rng, shape=shape, density=density)
        try:
            yield grid, astar(grid)
        except UnreachableGoalError:
            continue
        count -= 1


def is_subsequence(sub: np.ndarray, path: np.ndarray) -> bool:
    it = iter(map(tuple, path))
    return all(any(c == p for p in it) for c in map(tuple, sub))


def test_pruned_segments_never_cross_an_obstacle():
    for grid, result in reachable_grids(seed=1, count=12):
        wp = result.waypoints
        assert tuple(wp[0]) == grid.start and tuple(wp[-1]) == grid.goal
        assert is_subsequence(wp, result.cells)
        for a, b in itertools.pairwise(wp):
            assert segment_is_clear(grid.occupancy, a, b)


def test_pruning_is_minimal_against_brute_force():
    checked = 0
    for grid, result in reachable_grids(seed=2, count=40, shape=(7, 7, 4), density=0.3):
        cells = result.cells
        if len(cells) > 13:
            continue
        los = LineOfSight(grid.occupancy)
        fewest, shortest = None, np.inf
        inner = range(1, len(cells) - 1)
        for size in range(len(cells) - 1):
            for keep in itertools.combinations(inner, size):
                idx = [0, *keep, len(cells) - 1]
                sub = cells[idx]
                if los.visible_cells(sub[:-1], sub[1:]).all():
                    shortest = min(shortest, path_length(sub))
                    if fewest is None:
                        fewest = (len(idx), path_length(sub))
                    elif len(idx) == fewest[0]:
                        fewest = (len(idx), min(fewest[1], path_length(sub)))
        pruned = prune_waypoints(grid.occupancy, cells)
        assert (len(pruned), path_length(pruned)) == pytest.approx(fewest)
        assert path_length(shortest_subsequence(grid.occupancy, cells)) == pytest.approx(shortest)
        below = shortest_subsequence_below(los, cells, shortest + 1e-6)
        assert below is not None and path_length(below) == pytest.approx(shortest)
        assert shortest_subsequence_below(los, cells, shortest - 1e-6) is None
        checked += 1
    assert checked >= 15


def greedy_waypoints(los: LineOfSight, cells: np.ndarray) -> list[int]:
    """Jump to the farthest visible cell each time: the shortcut the paper's truncation is not."""
    out = [0]
    while out[-1] < len(cells) - 1:
        j = len(cells) - 1
        while not los.visible_cells(cells[out[-1]][None], cells[j][None])[0]:
            j -= 1
        out.append(j)
    return out


def test_dynamic_programme_never_needs_more_waypoints_than_greedy_and_sometimes_fewer():
    fewer = 0
    for grid, result in reachable_grids(seed=3, count=60):
        greedy = greedy_waypoints(LineOfSight(grid.occupancy), result.cells)
        assert len(result.waypoints) <= len(greedy)
        fewer += len(result.waypoints) < len(greedy)
    assert fewer > 0


def test_straight_path_keeps_its_ends_only():
    occ = np.zeros((6, 2, 2), dtype=bool)
    path = np.array([[r, 0, 0] for r in range(6)])
    assert prune_waypoints(occ, path).tolist() == [[0, 0, 0], [5, 0, 0]]
    assert prune_waypoints(occ, path[:1]).tolist() == [[0, 0, 0]]


def test_broken_paths_are_refused():
    occ = np.zeros((4, 4, 1), dtype=bool)
    occ[1, 0, 0] = True
    with pytest.raises(PathError, match="cell 1 \\(1, 0, 0\\)"):
        prune_waypoints(occ, [[0, 0, 0], [1, 0, 0]])
    with pytest.raises(PathError, match=r"cells 0 .* and 1 .* have no line of sight"):
        prune_waypoints(occ, [[0, 0, 0], [1, 1, 0]])  # a diagonal past the obstacle's edge
    with pytest.raises(PathError, match="outside the grid"):
        prune_waypoints(occ, [[0, 0, 0], [0, -1, 0]])
    with pytest.raises(PathError, match="integer"):
        prune_waypoints(occ, [[0, 0, 0.5]])
    with pytest.raises(PathError, match="\\(K, 3\\)"):
        prune_waypoints(occ, np.zeros((0, 3), dtype=int))


def test_path_length_hand_worked():
    assert path_length([[0, 0, 0], [3, 4, 0], [3, 4, 12]]) == pytest.approx(5 + 12)
    assert path_length([[1, 2, 3]]) == 0.0


def test_merge_duplicates():
    pts = np.array([[0, 0, 0], [0, 0, 0], [1, 0, 0], [1.0005, 0, 0], [2, 0, 0], [2, 0, 1e-4]])
    merged = merge_duplicates(pts, tol=1e-3)
    assert merged.tolist() == [[0, 0, 0], [1, 0, 0], [2, 0, 1e-4]]  # the true end is kept
    ints = np.array([[0, 0, 0], [0, 0, 0], [0, 1, 0]])
    assert merge_duplicates(ints, tol=0.0).tolist() == [[0, 0, 0], [0, 1, 0]]
    assert merge_duplicates(ints, tol=0.0).dtype == ints.dtype
    assert merge_duplicates([[1, 1, 1], [1, 1, 1]], tol=0.0).tolist() == [[1, 1, 1]]
    with pytest.raises(PathError, match="tol"):
        merge_duplicates(pts, tol=-1.0)
