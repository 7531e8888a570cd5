"""Named maps shipped with uavnav.

- ``paper`` (the whole project's default scenario), below;
- ``city``: a 40×40×15 city block read from the bundled height map ``presets/city.png``;
- ``random``: the seed-0 map of the default random generator (20×20×10, 20 % obstacles);
- ``detour``: a 12×13×4 cup facing the start (:mod:`uavnav.maps.detours`), where stepping to
  the neighbour nearest the goal never arrives and A* takes 19 steps.

``paper`` is the default: a 10×10×10 cube with box obstacles between start (1, 1, 1) and goal
(8, 8, 5), which lie 10.68 cells apart in a straight line, so trajectory lengths read like the
paper's (its best learned trajectory is 10.72 grid units). The paper does not publish its map;
this one is ours ("assumed"), built so that the straight line is blocked and a learner has to go
around or over.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from pathlib import Path

import numpy as np
from PIL import Image

from uavnav.errors import MapError
from uavnav.maps.detours import detour
from uavnav.maps.generate import RandomMapConfig, generate
from uavnav.maps.grid import GridMap
from uavnav.maps.image_grids import HeightmapConfig, load_heightmap

#: Folder of the data files shipped with the presets.
PRESET_DIR = Path(__file__).parent / "presets"

#: Boxes of the paper preset: (row0, row1, col0, col1, alt0, alt1), half-open ranges.
PAPER_BOXES = (
    (3, 5, 2, 6, 0, 7),  # a tall block across the diagonal near the start
    (6, 8, 5, 7, 0, 5),  # a lower block before the goal
    (2, 4, 7, 9, 0, 4),  # a side block
    (6, 9, 1, 3, 0, 3),  # a low block in the far corner
    (4, 7, 4, 6, 7, 9),  # an overhang high in the middle
)


def boxes_to_occupancy(
    shape: tuple[int, int, int], boxes: tuple[tuple[int, ...], ...]
) -> np.ndarray:
    """Fill half-open boxes (r0, r1, c0, c1, a0, a1) into a boolean grid."""
    occ = np.zeros(shape, dtype=bool)
    for r0, r1, c0, c1, a0, a1 in boxes:
        occ[r0:r1, c0:c1, a0:a1] = True
    return occ


def paper() -> GridMap:
    """The default 10×10×10 scenario (assumed; see module docstring)."""
    occ = boxes_to_occupancy((10, 10, 10), PAPER_BOXES)
    return GridMap(occ, start=(1, 1, 1), goal=(8, 8, 5), name="paper")


#: The city's street grid: half-open pixel ranges of the streets (same along rows and columns);
#: between them lie 4 × 4 blocks of 7 × 7 pixels.
CITY_STREETS = ((0, 2), (9, 12), (19, 21), (28, 31), (38, 40))
#: Where each block splits into its 2 × 2 buildings (rows, cols), offset from the block corner.
CITY_SPLITS = (
    ((3, 4), (4, 3), (3, 3), (4, 4)),
    ((4, 3), (3, 4), (4, 4), (3, 3)),
    ((3, 3), (4, 4), (3, 4), (4, 3)),
    ((4, 4), (3, 3), (4, 3), (3, 4)),
)
#: Building heights in cells (of 15) per block (block row, block col), buildings in reading order.
#: Block (1, 1) is a park; the towers are 15, 15, 14 and 13 cells tall.
CITY_HEIGHTS = (
    ((3, 5, 2, 4), (6, 8, 5, 7), (4, 2, 3, 5), (2, 3, 4, 2)),
    ((7, 9, 6, 15), (0, 0, 0, 0), (10, 8, 14, 9), (5, 6, 4, 7)),
    ((4, 6, 3, 5), (12, 9, 8, 11), (6, 15, 7, 5), (3, 4, 6, 2)),
    ((2, 4, 3, 5), (6, 5, 7, 4), (8, 6, 9, 13), (3, 2, 4, 3)),
)
CITY_ALTITUDES = 15
CITY_START = (1, 4, 1)  # on the northern street, one cell above the ground
CITY_GOAL = (38, 35, 1)  # on the southern street, across the whole block


def city_heights() -> np.ndarray:
    """The city's height in cells of every pixel (40 × 40 ints), from the tables above."""
    heights = np.zeros((40, 40), dtype=np.int64)
    blocks = [(a1, b0) for (_, a1), (b0, _) in itertools.pairwise(CITY_STREETS)]
    for i, (r0, r1) in enumerate(blocks):
        for j, (c0, c1) in enumerate(blocks):
            dr, dc = CITY_SPLITS[i][j]
            rows = ((r0, r0 + dr), (r0 + dr, r1))
            cols = ((c0, c0 + dc), (c0 + dc, c1))
            for k, (rr, cc) in enumerate((a, b) for a in rows for b in cols):
                heights[rr[0] : rr[1], cc[0] : cc[1]] = CITY_HEIGHTS[i][j][k]
    return heights


def city_image() -> np.ndarray:
    """The city height map as 8-bit intensities: height h cells → 17·h (white = 15 cells)."""
    return (city_heights() * (255 // CITY_ALTITUDES)).astype(np.uint8)


def write_city_png(path: Path = PRESET_DIR / "city.png") -> Path:
    """Regenerate the shipped height map (``python -c "from uavnav.maps.presets import *;
    write_city_png()"``); a test checks the shipped file still equals :func:`city_image`."""
    Image.fromarray(city_image()).save(path, optimize=True)
    return path


def city() -> GridMap:
    """A 40×40×15 city block: streets, buildings of varied heights and four towers."""
    cfg = HeightmapConfig(altitudes=CITY_ALTITUDES, threshold=0.02, scale=CITY_ALTITUDES)
    occ = load_heightmap(PRESET_DIR / "city.png", cfg)
    return GridMap(occ, start=CITY_START, goal=CITY_GOAL, name="city")


def random_preset() -> GridMap:
    """Seed 0 of the default random generator (20×20×10 at 20 % obstacles)."""
    return generate(RandomMapConfig(shape=(20, 20, 10), density=0.2), seed=0).replace(name="random")


PRESETS: dict[str, Callable[[], GridMap]] = {
    "paper": paper,
    "city": city,
    "random": random_preset,
    "detour": detour,
}


def preset(name: str) -> GridMap:
    """Build a named preset map."""
    try:
        build = PRESETS[name]
    except (KeyError, TypeError):  # TypeError: a list or mapping from a YAML file
        raise MapError(f"unknown map preset {name!r}; available: {sorted(PRESETS)}") from None
    return build()
