"""Exact distances to obstacle boxes against a brute force over every box."""

from __future__ import annotations

import numpy as np
import pytest

from uavnav.maps.grid import GridMap
from uavnav.maps.obstacle_distance import ObstacleDistance


def brute_force(grid: GridMap, points: np.ndarray) -> np.ndarray:
    """Distance from each point to every obstacle box, the least of them."""
    cell = np.asarray(grid.cell_size)
    lo = np.asarray(grid.origin) + np.argwhere(grid.occupancy) * cell
    gap = np.maximum(np.maximum(lo[None] - points[:, None], 0.0), points[:, None] - (lo + cell))
    return np.sqrt((gap**2).sum(axis=-1)).min(axis=1)


@pytest.mark.parametrize(
    ("seed", "cell_size"),
    [(0, (0.05, 0.05, 0.05)), (1, (0.7, 1.0, 0.5)), (2, (0.05, 0.2, 0.01)), (3, (1.0, 1.0, 1.0))],
)
def test_distances_match_brute_force_with_any_cells(seed, cell_size):
    rng = np.random.default_rng(seed)
    occ = rng.random((9, 8, 7)) < rng.uniform(0.05, 0.5)
    occ[2:6, 2:6, 2:6] = True  # a thick block: its inside cells are not on the surface
    occ[0, 0, 0] = occ[8, 7, 6] = False
    grid = GridMap(occ, (0, 0, 0), (8, 7, 6), cell_size=cell_size, origin=(1.0, -2.0, 0.5))
    size = np.array(grid.shape) * cell_size
    points = grid.origin + rng.uniform(-0.3, 1.3, size=(4000, 3)) * size
    distance = ObstacleDistance(grid)
    np.testing.assert_allclose(distance.to_obstacles(points), brute_force(grid, points), atol=1e-12)
    capped = distance.to_obstacles(points, upto=0.3 * min(cell_size))
    np.testing.assert_allclose(capped, np.minimum(brute_force(grid, points), 0.3 * min(cell_size)))
    edge = np.minimum(points - grid.origin, grid.origin + size - points).min(axis=1)
    np.testing.assert_allclose(distance.to_boundary(points), edge)


def test_a_map_without_obstacles_is_infinitely_far_and_the_cache_is_per_grid():
    grid = GridMap(np.zeros((3, 3, 3), bool), (0, 0, 0), (2, 2, 2))
    assert np.isinf(ObstacleDistance.of(grid).to_obstacles(np.zeros((2, 3)))).all()
    assert ObstacleDistance.of(grid) is ObstacleDistance.of(grid)
    assert ObstacleDistance.of(grid.replace()) is not ObstacleDistance.of(grid)
