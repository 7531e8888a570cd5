"""Named maps shipped with uavnav.

``paper`` is the default: a 10×10×10 cube with box obstacles between start (1, 1, 1) and goal
(8, 8, 5), which lie 10.68 cells apart in a straight line, so trajectory lengths read like the
paper's (its best learned trajectory is 10.72 grid units). The paper does not publish its map;
this one is ours ("assumed"), built so that the straight line is blocked and a learner has to go
around or over.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from uavnav.errors import MapError
from uavnav.maps.grid import GridMap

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


PRESETS: dict[str, Callable[[], GridMap]] = {"paper": paper}


def preset(name: str) -> GridMap:
    """Build a named preset map."""
    try:
        build = PRESETS[name]
    except KeyError:
        raise MapError(f"unknown map preset {name!r}; available: {sorted(PRESETS)}") from None
    return build()
