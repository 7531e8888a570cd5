"""Maps: the occupancy-grid record and the sources that build it (presets, generator, images)."""

from uavnav.maps.grid import MOVES, GridMap
from uavnav.maps.sources import load_map

__all__ = ["MOVES", "GridMap", "load_map"]
