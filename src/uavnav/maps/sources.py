"""Resolve a map argument to a :class:`GridMap`: preset, ``.npz``, ``.npy``, image, ROS or spec.

:func:`load_map` accepts

- a preset name (``paper``, ``city``, ``random``);
- a ``.npz`` map (the public format of :mod:`uavnav.maps.grid`);
- a ``.npy`` voxel array, shape (R, C, A), bool or 0/1 integers (True/1 = obstacle);
- an image: a height map (:mod:`uavnav.maps.images`, default options), or a slice stack when
  it is a multi-page TIFF or a folder of images;
- a ROS map_server ``.yaml`` (keys ``image, resolution, origin, negate, occupied_thresh,
  free_thresh``, optional ``mode``);
- a **map spec** ``.yaml``, which says how to read one of the above and adds what it lacks.

``.npy`` arrays, images and ROS maps carry no start or goal: give them in a map spec or through
the ``start``/``goal`` arguments (``--start``/``--goal`` on the command line), which also override
the cells of any other source.

Map spec YAML (paths are relative to the spec file; unknown keys are refused by name)::

    source: heightmap          # preset | npz | npy | heightmap | slices | ros | random
    image: city.png            # the height-map image
    altitudes: 15              # height-map options: altitudes, threshold, scale, levels, invert
    threshold: 0.05
    start: [1, 5, 1]           # (row, col, altitude); required when the source has none
    goal: [38, 34, 1]
    cell_size: 2.0             # metres, one value or [rows, cols, altitude] (default 1, or ROS's)
    origin: [0.0, 0.0, 0.0]    # metres, the grid corner (default 0, or ROS's)
    name: city                 # label in figures (default: the spec file's stem)

Each source names its input with one key and accepts its reader's options:

=============  ==============  ======================================================
``source``     input key       options
=============  ==============  ======================================================
``preset``     ``preset``      —
``npz``        ``file``        —
``npy``        ``file``        —
``heightmap``  ``image``       ``altitudes threshold scale levels invert``
``slices``     ``images``      a list of files, a folder or a multi-page TIFF;
                               ``threshold invert``
``ros``        ``map``         the map_server YAML; ``altitudes obstacle_height unknown
                               altitude_cell_size``
``random``     ``seed``        every :class:`~uavnav.maps.generate.RandomMapConfig` field
                               (``start``/``goal`` are kept free and reachable)
=============  ==============  ======================================================
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from uavnav.config import from_dict, read_text, safe_load_unique
from uavnav.errors import MapError, UavnavError
from uavnav.maps.generate import RandomMapConfig, generate
from uavnav.maps.grid import (
    Cell,
    GridMap,
    check_size,
    describe_bytes,
    dtype_name,
    read_npy_header,
    real_array,
)
from uavnav.maps.images import (
    IMAGE_SUFFIXES,
    ROS_REQUIRED_KEYS,
    HeightmapConfig,
    RosMapConfig,
    SliceConfig,
    image_frames,
    load_heightmap,
    load_ros_map,
    load_slices,
)
from uavnav.maps.presets import PRESETS, preset

#: Keys every map spec may hold, whatever its source.
COMMON_KEYS = ("source", "name", "start", "goal", "cell_size", "origin")

#: Per source: the key that names its input, and the dataclass of its options.
SOURCES: dict[str, tuple[str, type | None]] = {
    "preset": ("preset", None),
    "npz": ("file", None),
    "npy": ("file", None),
    "heightmap": ("image", HeightmapConfig),
    "slices": ("images", SliceConfig),
    "ros": ("map", RosMapConfig),
    "random": ("seed", RandomMapConfig),
}


def _option_names(cls: type | None) -> list[str]:
    if cls is None:
        return []
    # start and goal of a random map come from the spec's common keys.
    return [f.name for f in dataclasses.fields(cls) if f.name not in ("start", "goal")]


#: dtype kinds a ``.npy`` voxel array may have: bool, or signed/unsigned integers holding 0/1.
NPY_KINDS = "biu"


def load_npy(path: str | Path) -> np.ndarray:
    """A ``.npy`` voxel array as bool (R, C, A); shape, dtype and size are checked from the
    header before any data is read."""
    path = Path(path)
    where = f"voxel file {path}"
    if os.path.isdir(path):
        raise MapError(f"{where} is a folder, not a .npy file")
    if not os.path.isfile(path):
        raise MapError(f"{where} does not exist")
    try:
        with open(path, "rb") as handle:
            head = handle.read(64)
            if not head:
                raise MapError(f"{where} is empty (0 bytes); expected a .npy array")
            if head.startswith((b"PK\x03\x04", b"PK\x05\x06")):
                raise MapError(
                    f"{where} is a zip archive (a .npz map?), not a .npy array; rename it to .npz"
                )
            if not head.startswith(b"\x93NUMPY"):
                raise MapError(f"{where} is not a .npy array: {describe_bytes(head)}")
            handle.seek(0)
            shape, dtype = read_npy_header(handle, where)
            if len(shape) != 3:
                raise MapError(
                    f"{where} holds a {len(shape)}D array of shape {shape}; expected "
                    "3D (rows, cols, altitudes)"
                )
            if dtype.kind not in NPY_KINDS or dtype.hasobject:
                raise MapError(
                    f"{where} has dtype {dtype_name(dtype)}; expected bool or 0/1 integers"
                )
            check_size(shape, where)
            need = math.prod(shape) * dtype.itemsize
            have = path.stat().st_size - handle.tell()
            if have < need:
                raise MapError(
                    f"{where} is truncated: its header declares {need:,} bytes of data for shape "
                    f"{shape}, but only {have:,} follow"
                )
            handle.seek(0)
            arr = np.lib.format.read_array(handle, allow_pickle=False)
    except MapError:
        raise
    except Exception as exc:  # OSError, or numpy's ValueError for a corrupt file
        raise MapError(f"{where} cannot be read: {' '.join(str(exc).split())}") from None
    if arr.dtype == np.bool_:
        return arr
    bad = (arr != 0) & (arr != 1)
    if bad.any():
        cell = tuple(int(v) for v in np.argwhere(bad)[0])
        raise MapError(f"{where} has value {arr[cell]} at cell {cell}; expected only 0 and 1")
    return arr.astype(bool)


def _cell_or_none(value: Any, name: str, where: str) -> Cell | None:
    if value is None:
        return None
    expected = "3 integers [row, col, altitude]"
    try:
        arr = real_array(value, name, expected)
    except MapError as exc:
        raise MapError(f"{where}: {exc}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
        raise MapError(f"{where}: {name} must be {expected}, got {value!r}")
    return (int(arr[0]), int(arr[1]), int(arr[2]))


def _build(
    occupancy: np.ndarray,
    where: str,
    name: str,
    start: Cell | None,
    goal: Cell | None,
    cell_size: Any = None,
    origin: Any = None,
) -> GridMap:
    for label, cell in (("start", start), ("goal", goal)):
        if cell is None:
            raise MapError(
                f"{where} carries no {label} cell; give {label}: [row, col, altitude] in a map "
                f"spec YAML or --{label} r,c,a"
            )
    kwargs: dict[str, Any] = {"name": name}
    if cell_size is not None:
        kwargs["cell_size"] = cell_size
    if origin is not None:
        kwargs["origin"] = origin
    try:
        return GridMap(occupancy, start=start, goal=goal, **kwargs)  # type: ignore[arg-type]
    except MapError as exc:
        raise MapError(f"{where}: {exc}") from None


def _override(grid: GridMap, where: str, **changes: Any) -> GridMap:
    changes = {k: v for k, v in changes.items() if v is not None}
    if not changes:
        return grid
    try:
        return grid.replace(**changes)
    except MapError as exc:
        raise MapError(f"{where}: {exc}") from None


def _read_yaml(path: Path) -> dict[str, Any]:
    where = f"map file {path}"
    data = safe_load_unique(read_text(path, where, MapError), where, MapError)
    if not isinstance(data, dict):
        raise MapError(f"{where} must hold a mapping (a map spec or a ROS map)")
    keys = [k for k in data if not isinstance(k, str)]
    if keys:
        raise MapError(f"{where}: key {keys[0]!r} must be a string (quote it)")
    return data


def _options(cls: type | None, data: dict[str, Any], where: str) -> Any:
    if cls is None:
        return None
    fields = {k: data[k] for k in _option_names(cls) if k in data}
    try:
        return from_dict(cls, fields)
    except UavnavError as exc:
        raise type(exc)(f"{where}: {exc}") from None


def load_spec(path: str | Path, start: Cell | None = None, goal: Cell | None = None) -> GridMap:
    """A map spec YAML (see the module docstring) as a validated map."""
    path = Path(path)
    data = _read_yaml(path)
    where = f"map spec {path}"
    source = data.get("source")
    if not isinstance(source, str) or source not in SOURCES:
        raise MapError(f"{where}: source must be one of {list(SOURCES)}, got {source!r}")
    input_key, cls = SOURCES[source]
    allowed = [*COMMON_KEYS, input_key, *_option_names(cls)]
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise MapError(
            f"{where}: unknown key(s) {unknown} for source {source!r}; allowed: {allowed}"
        )
    if input_key not in data:
        raise MapError(f"{where}: source {source!r} needs key {input_key!r}")
    start = start or _cell_or_none(data.get("start"), "start", where)
    goal = goal or _cell_or_none(data.get("goal"), "goal", where)
    name = str(data.get("name") or path.stem)
    value = data[input_key]
    common = {"cell_size": data.get("cell_size"), "origin": data.get("origin")}

    def file(key_value: Any) -> Path:
        if not isinstance(key_value, str) or not key_value:
            raise MapError(f"{where}: {input_key} must be a file name, got {key_value!r}")
        return path.parent / key_value

    if source == "preset":
        if not isinstance(value, str) or value not in PRESETS:
            raise MapError(f"{where}: preset must be one of {sorted(PRESETS)}, got {value!r}")
        grid = preset(value)
        return _override(grid, where, start=start, goal=goal, name=name, **common)
    if source == "npz":
        grid = GridMap.load(file(value), name=name)
        return _override(grid, where, start=start, goal=goal, **common)
    if source == "random":
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise MapError(f"{where}: seed must be a non-negative integer, got {value!r}")
        cfg = _options(cls, data, where)
        cfg = dataclasses.replace(cfg, start=start, goal=goal)
        grid = generate(cfg, value).replace(name=name)
        return _override(grid, where, **common)
    opts = _options(cls, data, where)
    if source == "npy":
        occ = load_npy(file(value))
    elif source == "heightmap":
        occ = load_heightmap(file(value), opts)
    elif source == "slices":
        if isinstance(value, list):
            occ = load_slices([file(v) for v in value], opts)
        else:
            occ = load_slices(file(value), opts)
    else:  # ros
        metric = load_ros_map(file(value), opts)
        occ = metric.occupancy
        for key in ("cell_size", "origin"):
            if common[key] is None:
                common[key] = getattr(metric, key)
    return _build(occ, where, name, start, goal, **common)


def load_map(spec: str | Path, start: Cell | None = None, goal: Cell | None = None) -> GridMap:
    """Any map source (see the module docstring); ``start``/``goal`` override the source's."""
    text = str(spec)
    where = f"map {text!r}"
    start = _cell_or_none(start, "start", where)
    goal = _cell_or_none(goal, "goal", where)
    if text in PRESETS:
        return _override(preset(text), where, start=start, goal=goal)
    path = Path(text)
    suffix = path.suffix.lower()
    if not os.path.exists(path):
        raise MapError(
            f"cannot read map {text!r}: no such file, and not a preset name {sorted(PRESETS)}"
        )
    if os.path.isdir(path):
        return _build(load_slices(path), f"slice folder {path}", path.name, start, goal)
    if suffix == ".npz":
        return _override(GridMap.load(path), where, start=start, goal=goal)
    if suffix == ".npy":
        return _build(load_npy(path), f"voxel file {path}", path.stem, start, goal)
    if suffix in (".yaml", ".yml"):
        data = _read_yaml(path)
        if "source" in data:
            return load_spec(path, start, goal)
        if "image" in data and "resolution" in data:
            metric = load_ros_map(path)
            return _build(
                metric.occupancy,
                f"ROS map {path}",
                path.stem,
                start,
                goal,
                metric.cell_size,
                metric.origin,
            )
        raise MapError(
            f"map file {path} is neither a map spec (it needs a 'source' key) nor a ROS map "
            f"(it needs keys {list(ROS_REQUIRED_KEYS)})"
        )
    if suffix in IMAGE_SUFFIXES:
        if suffix in (".tif", ".tiff") and image_frames(path)[2] > 1:
            return _build(load_slices(path), f"slice stack {path}", path.stem, start, goal)
        return _build(load_heightmap(path), f"height map {path}", path.stem, start, goal)
    raise MapError(
        f"cannot read map {text!r}: expected a preset name {sorted(PRESETS)}, a .npz, .npy, "
        f"image ({', '.join(IMAGE_SUFFIXES)}), ROS .yaml or map-spec .yaml file, or a folder"
    )
