"""Maps: the occupancy-grid record and the sources that build it (presets, generator, images)."""

from uavnav.maps.generate import RandomMapConfig, generate, generate_many
from uavnav.maps.grid import MOVES, GridMap
from uavnav.maps.sources import load_map

__all__ = ["MOVES", "GridMap", "RandomMapConfig", "generate", "generate_many", "load_map"]
