"""Occupancy grids from environmental images, as the paper builds its 3D environment.

Three readers, each returning a boolean (R, C, A) array (True = obstacle) and refusing a grid too
large for memory from the image header alone, before any pixel is decoded:

- **height map**: one grayscale image whose intensity is an obstacle's height. Image row → grid
  row, image column → grid column. With ``v`` the intensity as a fraction of white (0..1),
  pixels with ``v < threshold`` are ground; the others are obstacles ``max(1, ⌊v·scale + ½⌋)``
  cells tall (``v`` first rounded to ``levels`` steps when ``levels`` is set), clipped to the
  grid's ``altitudes``, filled from altitude 0 up.
- **slice stack**: one image per altitude (first = ground), given as a list of files, a folder
  (image files in natural order: ``s2`` before ``s10``) or one multi-page TIFF. A pixel is an
  obstacle where ``v ≥ threshold``.
- **ROS map_server map**: a ``.yaml`` with keys ``image, resolution, origin, negate,
  occupied_thresh, free_thresh`` and optional ``mode`` (``trinary``/``scale``/``raw``), and the
  image it names (relative to the YAML). As in map_server, ``p = (255 − x)/255`` (``x/255`` with
  ``negate: 1``); ``p > occupied_thresh`` is occupied, ``p < free_thresh`` free, the rest unknown
  (``raw``: ``p = x/100``, values over 100 unknown). ROS's frame has x along image columns and y
  up the image, so grid row = x index, grid column = y index (``y = 0`` at the image's bottom),
  cell size = resolution and origin = ``(origin_x, origin_y, 0)``. Occupied cells become columns
  ``obstacle_height`` cells tall.

Intensities: 8-bit images are divided by 255, 16-bit by 65535, 1-bit are 0/1, float images must
already lie in [0, 1]; colour images are converted to luma first.
"""

from __future__ import annotations

import math
import os
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np
from PIL import Image, UnidentifiedImageError

from uavnav.config.user_files import read_text, safe_load_unique
from uavnav.errors import MapError
from uavnav.maps.grid import check_size, describe_bytes

#: File suffixes read as images (a folder of slices keeps only these).
IMAGE_SUFFIXES = (".png", ".pgm", ".ppm", ".pbm", ".bmp", ".gif", ".jpg", ".jpeg", ".tif", ".tiff")

ROS_REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
ROS_OPTIONAL_KEYS = ("mode",)


# -- reading pixels -----------------------------------------------------------------------------
def _detail(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _open(path: Path) -> Image.Image:
    """Open lazily (header only); every failure names the file."""
    if os.path.isdir(path):
        raise MapError(f"image file {path} is a folder, not an image file")
    if not os.path.isfile(path):
        raise MapError(f"image file {path} does not exist")
    if path.stat().st_size == 0:
        raise MapError(f"image file {path} is empty (0 bytes)")
    try:
        with warnings.catch_warnings():
            # A huge image is refused below by check_size, with a clearer message.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            warnings.simplefilter("ignore", UserWarning)  # "Corrupt EXIF data": errors follow
            return Image.open(path)
    except Image.DecompressionBombError as exc:
        raise MapError(f"image file {path} is too large to read as a map: {exc}") from None
    except UnidentifiedImageError:
        with open(path, "rb") as handle:
            head = handle.read(64)
        raise MapError(
            f"image file {path} is not a readable image ({', '.join(IMAGE_SUFFIXES)}): "
            f"{describe_bytes(head)}"
        ) from None
    except Exception as exc:  # Pillow's plugins raise many types for a corrupt header
        raise MapError(f"image file {path} is not a readable image: {_detail(exc)}") from None


def image_frames(path: str | Path) -> tuple[int, int, int]:
    """(height, width, pages) of an image file, read from its header only."""
    path = Path(path)
    with _open(path) as im:
        width, height = im.size
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                pages = int(getattr(im, "n_frames", 1))
        except Exception as exc:  # counting pages walks the file: a cut one fails here
            raise MapError(
                f"image file {path} is truncated or corrupt (counting its pages): {_detail(exc)}"
            ) from None
    if width < 1 or height < 1:
        raise MapError(f"image file {path} is empty ({width}×{height} pixels)")
    return height, width, pages


def _frame_to_gray(im: Image.Image, path: Path) -> np.ndarray:
    """The current frame as float intensities in [0, 1], shape (height, width)."""
    mode = im.mode
    if mode == "1":
        return np.asarray(im, dtype=bool).astype(float)
    if mode.startswith("I;16"):
        return np.asarray(im).astype(float) / 65535.0
    if mode == "I":
        return np.asarray(im).astype(float) / 65535.0
    if mode == "F":
        arr = np.asarray(im, dtype=float)
        if not np.all(np.isfinite(arr)) or arr.min() < 0 or arr.max() > 1:
            raise MapError(f"image file {path}: float pixels must lie in [0, 1]")
        return arr
    if mode != "L":
        im = im.convert("LA" if "A" in mode else "L").convert("L")
    return np.asarray(im, dtype=float) / 255.0


def read_gray(path: str | Path, page: int = 0) -> np.ndarray:
    """One page of an image as intensities in [0, 1], shape (height, width)."""
    path = Path(path)
    with _open(path) as im:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                warnings.simplefilter("ignore", UserWarning)
                im.seek(page)
                im.load()
                gray = _frame_to_gray(im, path)
        except MapError:
            raise
        except Exception as exc:  # Pillow raises OSError, EOFError, ValueError, SyntaxError...
            raise MapError(
                f"image file {path} cannot be decoded (page {page}; truncated or corrupt?): "
                f"{_detail(exc)}"
            ) from None
    if gray.size == 0:
        raise MapError(f"image file {path} is empty (no pixels)")
    return gray


def _finite(value: float) -> bool:
    """math.isfinite that calls an int too large for a float infinite instead of raising."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _fraction(value: float, name: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MapError(f"{where}: {name} must be a number in [0, 1], got {value!r}")
    if not (_finite(value) and 0.0 <= value <= 1.0):
        raise MapError(f"{where}: {name} must be in [0, 1], got {value}")
    return float(value)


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
        if isinstance(self.altitudes, bool) or int(self.altitudes) != self.altitudes:
            raise MapError(f"{where}: altitudes must be an integer ≥ 1, got {self.altitudes!r}")
        if self.altitudes < 1:
            raise MapError(f"{where}: altitudes must be an integer ≥ 1, got {self.altitudes}")
        _fraction(self.threshold, "threshold", where)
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
        _fraction(self.threshold, "threshold", "slice stack")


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
                raise MapError(f"slice folder {path} cannot be listed: {_detail(exc)}") from None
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


# -- ROS map_server maps -------------------------------------------------------------------------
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
        if isinstance(self.altitudes, bool) or int(self.altitudes) != self.altitudes:
            raise MapError(f"{where}: altitudes must be an integer ≥ 1, got {self.altitudes!r}")
        if self.altitudes < 1:
            raise MapError(f"{where}: altitudes must be an integer ≥ 1, got {self.altitudes}")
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


class MetricGrid(NamedTuple):
    """An occupancy grid with the metric frame its source defines."""

    occupancy: np.ndarray
    """bool (R, C, A), True = obstacle."""
    cell_size: tuple[float, float, float]
    """Cell edges along rows, cols, altitude (metres)."""
    origin: tuple[float, float, float]
    """Metric position of the grid corner (metres)."""


def read_ros_yaml(path: str | Path) -> dict[str, object]:
    """The validated keys of a map_server YAML (every problem names the file and the key)."""
    path = Path(path)
    where = f"ROS map file {path}"
    data = safe_load_unique(read_text(path, where, MapError), where, MapError)
    if not isinstance(data, dict):
        raise MapError(f"{where} must hold a mapping of {list(ROS_REQUIRED_KEYS)}")
    keys = [k for k in data if not isinstance(k, str)]
    if keys:
        raise MapError(f"{where}: key {keys[0]!r} must be a string (quote it)")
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
    if isinstance(res, bool) or not isinstance(res, (int, float)) or not (_finite(res) and res > 0):
        raise MapError(f"{where}: resolution must be a positive number (metres/pixel), got {res!r}")
    origin = data["origin"]
    if (
        not isinstance(origin, list)
        or len(origin) != 3
        or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and _finite(v) for v in origin
        )
    ):
        raise MapError(f"{where}: origin must be [x, y, yaw] (3 numbers), got {origin!r}")
    if origin[2] != 0:
        raise MapError(
            f"{where}: origin yaw must be 0 (rotated maps are not supported), got {origin[2]}"
        )
    if data["negate"] not in (0, 1, True, False):
        raise MapError(f"{where}: negate must be 0 or 1, got {data['negate']!r}")
    occupied = _fraction(data["occupied_thresh"], "occupied_thresh", where)
    free = _fraction(data["free_thresh"], "free_thresh", where)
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
