"""ROS map_server maps: a 2D occupancy image with its metric frame, as a 3D grid.

A map is a ``.yaml`` with keys ``image, resolution, origin, negate, occupied_thresh,
free_thresh`` and optional ``mode`` (``trinary``/``scale``/``raw``), and the image it names
(relative to the YAML). As in map_server, ``p = (255 − x)/255`` (``x/255`` with ``negate: 1``);
``p > occupied_thresh`` is occupied, ``p < free_thresh`` free, the rest unknown (``raw``:
``p = x/100``, values over 100 unknown). ROS's frame has x along image columns and y up the
image, so grid row = x index, grid column = y index (``y = 0`` at the image's bottom), cell size
= resolution and origin = ``(origin_x, origin_y, 0)``. Occupied cells become columns
``obstacle_height`` cells tall.

The grid's size is refused from the image header alone, before any pixel is decoded.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from uavnav.errors import MapError
from uavnav.maps.checks import as_fraction, check_altitudes, check_size, is_finite
from uavnav.maps.files import read_yaml_mapping
from uavnav.maps.grid import MetricGrid
from uavnav.maps.image_decode import image_frames, read_gray

ROS_REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
ROS_OPTIONAL_KEYS = ("mode",)


@dataclass(frozen=True)
class RosMapConfig:
    """How a 2D ROS map becomes a 3D grid."""

    altitudes: int = 10
    """Altitude cells of the grid."""
    obstacle_height: int | None = None
    """Height in cells of an occupied cell's column; None: ``altitudes``."""
    unknown: Literal["obstacle", "free"] = "obstacle"
    """What unknown cells (between free_thresh and occupied_thresh) become."""
    altitude_cell_size: float | None = None
    """Vertical cell size (metres); None: the map's resolution (cubic cells)."""

    def __post_init__(self) -> None:
        where = "ROS map"
        check_altitudes(self.altitudes, where)
        h = self.obstacle_height
        if h is not None and (int(h) != h or not 1 <= h <= self.altitudes):
            raise MapError(
                f"{where}: obstacle_height must be an integer in [1, altitudes={self.altitudes}], "
                f"got {h}"
            )
        if self.unknown not in ("obstacle", "free"):
            raise MapError(f"{where}: unknown must be 'obstacle' or 'free', got {self.unknown!r}")
        z = self.altitude_cell_size
        if z is not None and not (math.isfinite(z) and z > 0):
            raise MapError(f"{where}: altitude_cell_size must be positive (metres), got {z}")


def read_ros_yaml(path: str | Path) -> dict[str, object]:
    """The validated keys of a map_server YAML (every problem names the file and the key)."""
    path = Path(path)
    where = f"ROS map file {path}"
    data = read_yaml_mapping(path, where, f"a mapping of {list(ROS_REQUIRED_KEYS)}")
    missing = [k for k in ROS_REQUIRED_KEYS if k not in data]
    if missing:
        raise MapError(f"ROS map file {path} lacks key(s) {missing}")
    unknown = sorted(set(data) - set(ROS_REQUIRED_KEYS) - set(ROS_OPTIONAL_KEYS))
    if unknown:
        raise MapError(
            f"ROS map file {path} has unknown key(s) {unknown}; allowed: "
            f"{list(ROS_REQUIRED_KEYS + ROS_OPTIONAL_KEYS)}"
        )
    if not isinstance(data["image"], str) or not data["image"]:
        raise MapError(f"{where}: image must be a file name, got {data['image']!r}")
    res = data["resolution"]
    if (
        isinstance(res, bool)
        or not isinstance(res, (int, float))
        or not (is_finite(res) and res > 0)
    ):
        raise MapError(f"{where}: resolution must be a positive number (metres/pixel), got {res!r}")
    origin = data["origin"]
    if (
        not isinstance(origin, list)
        or len(origin) != 3
        or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and is_finite(v) for v in origin
        )
    ):
        raise MapError(f"{where}: origin must be [x, y, yaw] (3 numbers), got {origin!r}")
    if origin[2] != 0:
        raise MapError(
            f"{where}: origin yaw must be 0 (rotated maps are not supported), got {origin[2]}"
        )
    if data["negate"] not in (0, 1, True, False):
        raise MapError(f"{where}: negate must be 0 or 1, got {data['negate']!r}")
    occupied = as_fraction(data["occupied_thresh"], "occupied_thresh", where)
    free = as_fraction(data["free_thresh"], "free_thresh", where)
    if free > occupied:
        raise MapError(
            f"{where}: free_thresh ({free}) must not exceed occupied_thresh ({occupied})"
        )
    mode = data.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise MapError(f"{where}: mode must be trinary, scale or raw, got {mode!r}")
    return {**data, "mode": mode, "negate": bool(data["negate"])}


def load_ros_map(path: str | Path, cfg: RosMapConfig | None = None) -> MetricGrid:
    """A map_server ``.yaml`` + image as a 3D grid with its metric frame (see module docstring)."""
    cfg = cfg or RosMapConfig()
    path = Path(path)
    meta = read_ros_yaml(path)
    image = path.parent / str(meta["image"])
    if os.path.isdir(image):
        raise MapError(f"ROS map file {path}: image {image} (key 'image') is a folder")
    if not os.path.isfile(image):
        raise MapError(f"ROS map file {path}: image {image} (key 'image') does not exist")
    height, width, _ = image_frames(image)
    check_size((width, height, cfg.altitudes), f"ROS map {path}")
    gray = read_gray(image)
    if meta["mode"] == "raw":
        x = np.rint(gray * 255.0)
        p = x / 100.0
        known = x <= 100
    else:
        p = gray if meta["negate"] else 1.0 - gray
        known = np.ones_like(p, dtype=bool)
    occupied = known & (p > float(meta["occupied_thresh"]))  # type: ignore[arg-type]
    free = known & (p < float(meta["free_thresh"]))  # type: ignore[arg-type]
    blocked = occupied | (~free & ~occupied if cfg.unknown == "obstacle" else False)
    # image row 0 is the top (largest y); grid row = x index (image column), col = y index.
    plan = np.flipud(blocked).T
    top = cfg.altitudes if cfg.obstacle_height is None else int(cfg.obstacle_height)
    occ = np.zeros((*plan.shape, cfg.altitudes), dtype=bool)
    occ[:, :, :top] = plan[:, :, None]
    res = float(meta["resolution"])  # type: ignore[arg-type]
    z = res if cfg.altitude_cell_size is None else float(cfg.altitude_cell_size)
    ox, oy, _ = meta["origin"]  # type: ignore[misc]
    return MetricGrid(occ, (res, res, z), (float(ox), float(oy), 0.0))
