"""The seeded random map generator."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import ndimage

from uavnav.errors import ConfigError, UavnavError, UnreachableGoalError
from uavnav.maps.generate import RandomMapConfig, corridor, generate, generate_many


def _bfs_reachable(occ: np.ndarray, start, goal) -> bool:
    """Plain breadth-first search, an independent reference for reachability."""
    seen = {tuple(start)}
    frontier = [tuple(start)]
    while frontier:
        nxt = []
        for r, c, a in frontier:
            for d in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)):
                cell = (r + d[0], c + d[1], a + d[2])
                if cell in seen or not all(0 <= cell[i] < occ.shape[i] for i in range(3)):
                    continue
                if not occ[cell]:
                    seen.add(cell)
                    nxt.append(cell)
        frontier = nxt
    return tuple(goal) in seen


def test_same_seed_same_map_and_different_seeds_differ():
    cfg = RandomMapConfig()
    a, b = generate(cfg, 7), generate(cfg, 7)
    assert np.array_equal(a.occupancy, b.occupancy) and (a.start, a.goal) == (b.start, b.goal)
    c = generate(cfg, 8)
    assert not np.array_equal(a.occupancy, c.occupancy)
    bank = generate_many(cfg, range(20))
    assert len({m.occupancy.tobytes() for m in bank}) == 20
    assert np.array_equal(bank[7].occupancy, a.occupancy)  # a bank map depends on its seed only


@pytest.mark.parametrize("density", [0.0, 0.2, 0.45, 0.6])
def test_goal_reachable_on_many_seeds_and_density_on_target(density):
    cfg = RandomMapConfig(shape=(12, 10, 6), density=density)
    for grid in generate_many(cfg, range(40)):
        assert _bfs_reachable(grid.occupancy, grid.start, grid.goal)
        # voxels top the budget up exactly; only a carved corridor removes obstacles
        assert abs(grid.density - density) <= 0.03
        assert math.dist(grid.start, grid.goal) >= cfg.min_distance - 1e-9


def test_shapes_obey_their_mix():
    # columns only: every obstacle stands on an obstacle (or the ground) — no overhangs
    cols = generate(RandomMapConfig(density=0.3, box_weight=0, voxel_weight=0), 3).occupancy
    assert np.all(cols[:, :, 1:] <= cols[:, :, :-1])
    # single voxels only: scattered cells, many isolated
    vox = generate(RandomMapConfig(density=0.05, column_weight=0, box_weight=0), 3).occupancy
    _, n = ndimage.label(vox, structure=ndimage.generate_binary_structure(3, 1))
    assert n > 0.8 * vox.sum()


def test_given_start_and_goal_are_kept():
    cfg = RandomMapConfig(shape=(10, 10, 5), density=0.4, start=(0, 0, 0), goal=(9, 9, 4))
    for grid in generate_many(cfg, range(10)):
        assert grid.start == (0, 0, 0) and grid.goal == (9, 9, 4)
        assert _bfs_reachable(grid.occupancy, grid.start, grid.goal)


def test_corridor_is_carved_when_tries_run_out():
    # the goal is sealed in by columns at 60 % with one try; carving must open a way
    cfg = RandomMapConfig(
        shape=(8, 8, 2), density=0.6, start=(0, 0, 0), goal=(7, 7, 0), max_tries=1,
        column_weight=1, box_weight=0, voxel_weight=0,
    )  # fmt: skip
    carved = 0
    for seed in range(30):
        strict = dataclasses.replace(cfg, carve=False)
        try:
            generate(strict, seed)
        except UnreachableGoalError:
            carved += 1
            grid = generate(cfg, seed)
            assert _bfs_reachable(grid.occupancy, grid.start, grid.goal)
            assert not any(grid.occupancy[c] for c in corridor(grid.start, grid.goal))
    assert carved > 0, "the scenario should need carving on some seeds"


def test_corridor_is_a_six_connected_monotone_path():
    path = corridor((0, 5, 1), (3, 1, 3))
    assert path[0] == (0, 5, 1) and path[-1] == (3, 1, 3)
    assert len(path) == 1 + 3 + 4 + 2
    steps = np.abs(np.diff(np.array(path), axis=0)).sum(axis=1)
    assert np.all(steps == 1)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"density": 0.7}, "density"),
        ({"density": -0.1}, "density"),
        ({"shape": (0, 5, 5)}, "shape"),
        ({"shape": (5, 5)}, "shape"),
        ({"box_size_min": (3, 1, 1), "box_size_max": (2, 4, 4)}, r"box_size_max\[0\]"),
        ({"shape": (5, 5, 2), "box_size_min": (1, 1, 3)}, r"box_size_min\[2\]"),
        ({"column_height_min": 0}, "column_height_min"),
        ({"column_weight": 0, "box_weight": 0, "voxel_weight": 0}, "all 0"),
        ({"voxel_weight": -1.0}, "voxel_weight"),
        ({"start": (20, 0, 0)}, "start"),
        ({"start": (1, 1, 1), "goal": (1, 1, 1)}, "same cell"),
        ({"min_distance_fraction": 1.5}, "min_distance_fraction"),
        ({"max_tries": 0}, "max_tries"),
        ({"shape": (1000, 1000, 100)}, "downsample"),
    ],
)
def test_bad_config_names_the_field(fields, message):
    with pytest.raises(ConfigError, match=message):
        RandomMapConfig(**fields)


def test_bad_seed_is_refused():
    with pytest.raises(UavnavError, match="seed"):
        generate(RandomMapConfig(), -1)
