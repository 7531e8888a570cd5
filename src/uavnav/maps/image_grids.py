"""Occupancy grids from environmental images, as the paper builds its 3D environment: height
maps and slice stacks.

Both readers return a boolean (R, C, A) array (True = obstacle) and refuse a grid too large for
memory from the image header alone, before any pixel is decoded (:mod:`uavnav.maps.image_decode`
reads the pixels; ``v`` below is an intensity as a fraction of white, 0..1):

- **height map**: one grayscale image whose intensity is an obstacle's height. Image row → grid
  row, image column → grid column. Pixels with ``v < threshold`` are ground; the others are
  obstacles ``max(1, ⌊v·scale + ½⌋)`` cells tall (``v`` first rounded to ``levels`` steps when
  ``levels`` is set), clipped to the grid's ``altitudes``, filled from altitude 0 up.
- **slice stack**: one image per altitude (first = ground), given as a list of files, a folder
  (image files in natural order: ``s2`` before ``s10``) or one multi-page TIFF. A pixel is an
  obstacle where ``v ≥ threshold``.

A ROS map_server map, an image with a metric frame, is :mod:`uavnav.maps.ros_map`.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uavnav.errors import MapError, error_detail
from uavnav.maps.checks import as_fraction, check_altitudes, check_size
from uavnav.maps.image_decode import IMAGE_SUFFIXES, image_frames, read_gray


# -- height maps ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class HeightmapConfig:
    """How a grayscale height map becomes a 3D grid."""

    altitudes: int = 10
    """Altitude cells of the grid (its third size)."""
    threshold: float = 0.02
    """Intensities (fraction of white, 0..1) below this are ground, not obstacles."""
    scale: float | None = None
    """Height in cells of a white pixel; None: ``altitudes`` (white fills the column)."""
    levels: int | None = None
    """Round intensities to this many equal steps first (quantised building heights); None: off."""
    invert: bool = False
    """Read dark as tall (intensity v becomes 1 − v)."""

    def __post_init__(self) -> None:
        where = "height map"
        check_altitudes(self.altitudes, where)
        as_fraction(self.threshold, "threshold", where)
        if self.scale is not None and not (math.isfinite(self.scale) and self.scale > 0):
            raise MapError(f"{where}: scale must be a positive number of cells, got {self.scale}")
        if self.levels is not None and (int(self.levels) != self.levels or self.levels < 1):
            raise MapError(f"{where}: levels must be an integer ≥ 1, got {self.levels}")


def heights_from_intensity(gray: np.ndarray, cfg: HeightmapConfig) -> np.ndarray:
    """Obstacle height in cells (int, 0 = ground) of every pixel of an intensity image."""
    v = np.asarray(gray, dtype=float)
    if v.ndim != 2 or v.size == 0:
        raise MapError(f"height map must be a non-empty 2D image, got shape {v.shape}")
    if cfg.invert:
        v = 1.0 - v
    ground = v < cfg.threshold
    if cfg.levels is not None:
        v = np.floor(v * cfg.levels + 0.5) / cfg.levels
    scale = float(cfg.altitudes if cfg.scale is None else cfg.scale)
    heights = np.maximum(1, np.floor(v * scale + 0.5)).astype(np.int64)
    heights = np.minimum(heights, cfg.altitudes)
    heights[ground] = 0
    return heights


def extrude(heights: np.ndarray, altitudes: int) -> np.ndarray:
    """bool (R, C, altitudes): cell (r, c, a) is an obstacle when ``a < heights[r, c]``."""
    check_size((*heights.shape, altitudes), "extruded grid")
    return np.arange(altitudes) < np.asarray(heights)[..., None]


def load_heightmap(path: str | Path, cfg: HeightmapConfig | None = None) -> np.ndarray:
    """A height-map image file as a bool (rows, cols, altitudes) grid (see module docstring)."""
    cfg = cfg or HeightmapConfig()
    path = Path(path)
    height, width, _ = image_frames(path)
    check_size((height, width, cfg.altitudes), f"height map {path}")
    return extrude(heights_from_intensity(read_gray(path), cfg), cfg.altitudes)


# -- slice stacks --------------------------------------------------------------------------------
@dataclass(frozen=True)
class SliceConfig:
    """How per-altitude slice images become a 3D grid."""

    threshold: float = 0.5
    """A pixel whose intensity (fraction of white, 0..1) is at least this is an obstacle."""
    invert: bool = False
    """Read dark as obstacle (intensity v becomes 1 − v)."""

    def __post_init__(self) -> None:
        as_fraction(self.threshold, "threshold", "slice stack")


def _natural_key(path: Path) -> list[object]:
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", path.name)]


def slice_files(source: str | Path | Sequence[str | Path]) -> list[tuple[Path, int]]:
    """The (file, page) of every altitude slice, ground first, from a list, folder or TIFF."""
    if isinstance(source, (str, Path)):
        path = Path(source)
        if os.path.isdir(path):
            try:
                entries = list(path.iterdir())
            except OSError as exc:
                raise MapError(
                    f"slice folder {path} cannot be listed: {error_detail(exc)}"
                ) from None
            files = sorted(
                (p for p in entries if p.suffix.lower() in IMAGE_SUFFIXES and os.path.isfile(p)),
                key=_natural_key,
            )
            if not files:
                raise MapError(
                    f"slice folder {path} holds no image files ({', '.join(IMAGE_SUFFIXES)})"
                )
        else:
            _, _, pages = image_frames(path)
            return [(path, page) for page in range(pages)]
    else:
        files = [Path(p) for p in source]
        if not files:
            raise MapError("slice stack: the list of slice images is empty")
    return [(p, 0) for p in files]


def load_slices(
    source: str | Path | Sequence[str | Path], cfg: SliceConfig | None = None
) -> np.ndarray:
    """Per-altitude images (list, folder or multi-page TIFF) as a bool (rows, cols, n) grid."""
    cfg = cfg or SliceConfig()
    slices = slice_files(source)
    first, _ = slices[0]
    size = image_frames(first)[:2]
    for path, _ in slices[1:]:
        other = image_frames(path)[:2]
        if other != size:
            raise MapError(
                f"slice {path} is {other[1]}×{other[0]} pixels but {first} is "
                f"{size[1]}×{size[0]}; every slice must have the same size"
            )
    check_size((*size, len(slices)), "slice stack")
    occ = np.empty((*size, len(slices)), dtype=bool)
    for a, (path, page) in enumerate(slices):
        v = read_gray(path, page)
        if v.shape != size:
            raise MapError(f"slice {path} page {page} has size {v.shape}, expected {size}")
        occ[:, :, a] = ((1.0 - v) if cfg.invert else v) >= cfg.threshold
    return occ
