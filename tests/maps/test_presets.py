"""The shipped maps: paper unchanged, the city height map, the random preset."""

from __future__ import annotations

import numpy as np
from PIL import Image

from uavnav.maps.generate import RandomMapConfig, generate
from uavnav.maps.presets import (
    CITY_STREETS,
    PRESET_DIR,
    city,
    city_heights,
    city_image,
    paper,
    preset,
)


def test_paper_is_unchanged():
    grid = paper()
    assert grid.shape == (10, 10, 10) and grid.start == (1, 1, 1) and grid.goal == (8, 8, 5)
    assert int(grid.occupancy.sum()) == 122
    assert grid.cell_size == (1.0, 1.0, 1.0) and grid.origin == (0.0, 0.0, 0.0)
    # the straight line start→goal is blocked (the learner must go around or over)
    line = np.linspace(grid.start, grid.goal, 200).round().astype(int)
    assert grid.occupancy[tuple(line.T)].any()
    grid.require_reachable()


def test_shipped_city_png_matches_its_design():
    shipped = np.asarray(Image.open(PRESET_DIR / "city.png"))
    assert shipped.shape == (40, 40) and np.array_equal(shipped, city_image())


def test_city_grid_is_the_extruded_design():
    grid = city()
    assert grid.shape == (40, 40, 15)
    heights = city_heights()
    assert np.array_equal(grid.occupancy.sum(axis=2), heights)
    # columns are solid from the ground up: no floating cells
    assert np.all(grid.occupancy[:, :, 1:] <= grid.occupancy[:, :, :-1])
    for lo, hi in CITY_STREETS:  # every street is open at every altitude
        assert not grid.occupancy[lo:hi].any() and not grid.occupancy[:, lo:hi].any()
    assert (np.unique(heights) >= 13).sum() >= 2 and heights.max() == 15  # a few towers
    assert len(np.unique(heights)) >= 10  # varied heights
    # start and goal low, on opposite sides of the block, joined through the streets
    assert grid.start[2] <= 1 and grid.goal[2] <= 1
    assert grid.start[0] < 2 and grid.goal[0] >= 38
    grid.require_reachable()


def test_random_preset_is_seed_zero_of_the_default_generator():
    grid = preset("random")
    reference = generate(RandomMapConfig(shape=(20, 20, 10), density=0.2), 0)
    assert np.array_equal(grid.occupancy, reference.occupancy)
    assert abs(grid.density - 0.2) < 0.01 and grid.name == "random"
    grid.require_reachable()
