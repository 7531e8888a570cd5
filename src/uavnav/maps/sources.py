"""Resolve a map argument to a :class:`GridMap`: preset, ``.npz``, ``.npy``, image, ROS, spec, or
the files robots produce (point cloud, mesh, OctoMap).

:func:`load_map` accepts

- a preset name (``paper``, ``city``, ``random``);
- a ``.npz`` map (the public format of :mod:`uavnav.maps.grid`);
- a ``.npy`` voxel array, shape (R, C, A), bool or 0/1 integers (True/1 = obstacle);
- an image: a height map (:mod:`uavnav.maps.images`, default options), or a slice stack when
  it is a multi-page TIFF or a folder of images;
- a ROS map_server ``.yaml`` (keys ``image, resolution, origin, negate, occupied_thresh,
  free_thresh``, optional ``mode``);
- a point cloud ``.ply`` (without faces), ``.pcd``, ``.las``/``.laz``
  (:mod:`uavnav.maps.pointcloud`), a mesh ``.stl``, ``.obj``, ``.ply`` (with faces), ``.glb``
  (:mod:`uavnav.maps.mesh`) or an OctoMap ``.bt``/``.ot`` (:mod:`uavnav.maps.octomap`), gridded
  by :mod:`uavnav.maps.voxelize` with the ``voxels`` argument (``--cell-size``, ``--bounds``,
  ``--inflate``, ``--ground``); the grid keeps their metric frame (cell size, origin);
- a **map spec** ``.yaml``, which says how to read one of the above and adds what it lacks.

``.npy`` arrays, images, ROS maps and metric files carry no start or goal: give them in a map
spec or through the ``start``/``goal`` arguments (cells; ``--start``/``--goal`` on the command
line) or ``start_m``/``goal_m`` (metres, mapped to the cell holding the point; ``--start-m``/
``--goal-m``), which also override the cells of any other source.

Map spec YAML (paths are relative to the spec file; unknown keys are refused by name)::

    source: heightmap          # preset npz npy heightmap slices ros random pointcloud mesh octomap
    image: city.png            # the height-map image
    altitudes: 15              # height-map options: altitudes, threshold, scale, levels, invert
    threshold: 0.05
    start: [1, 5, 1]           # (row, col, altitude); required when the source has none
    goal: [38, 34, 1]          # (or start_m/goal_m: [x, y, z] in metres, in the grid's frame)
    cell_size: 2.0             # metres, one value or [rows, cols, altitude] (default 1, or ROS's)
    origin: [0.0, 0.0, 0.0]    # metres, the grid corner (default 0, or ROS's)
    name: city                 # label in figures (default: the spec file's stem)

Each source names its input with one key and accepts its reader's options:

==============  ==============  ======================================================
``source``      input key       options
==============  ==============  ======================================================
``preset``      ``preset``      —
``npz``         ``file``        —
``npy``         ``file``        —
``heightmap``   ``image``       ``altitudes threshold scale levels invert``
``slices``      ``images``      a list of files, a folder or a multi-page TIFF;
                                ``threshold invert``
``ros``         ``map``         the map_server YAML; ``altitudes obstacle_height unknown
                                altitude_cell_size``
``random``      ``seed``        every :class:`~uavnav.maps.generate.RandomMapConfig` field
                                (``start``/``goal`` are kept free and reachable)
``pointcloud``  ``file``        ``.ply .pcd .las .laz``; ``cell_size bounds inflate
                                ground`` (:class:`~uavnav.maps.voxelize.VoxelConfig`)
``mesh``        ``file``        ``.stl .obj .ply .glb``; the same options
``octomap``     ``file``        ``.bt .ot``; the same options (``cell_size`` defaults to
                                the OctoMap's resolution)
==============  ==============  ======================================================

For the last three, ``cell_size`` is the size the data is gridded at and ``origin`` is refused:
the grid's corner is the bounds' minimum. A metric spec reads, for example::

    source: pointcloud
    file: scan.las
    cell_size: 0.5             # metres
    bounds: [0, 0, 0, 40, 40, 10]
    inflate: 0.3               # the vehicle's radius (metres)
    ground: 0.2                # drop the ground returns
    start_m: [1, 1, 2]
    goal_m: [38, 38, 2]
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from uavnav.config.convert import from_dict
from uavnav.config.user_files import read_text, safe_load_unique
from uavnav.errors import MapError, UavnavError
from uavnav.maps.generate import RandomMapConfig, generate
from uavnav.maps.grid import (
    Cell,
    GridMap,
    _as_cell_size,
    _as_origin,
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
from uavnav.maps.mesh import MESH_SUFFIXES, Mesh, read_mesh, voxelize_mesh
from uavnav.maps.octomap import OCTOMAP_SUFFIXES, read_octomap, voxelize_leaves
from uavnav.maps.ply import read_ply
from uavnav.maps.pointcloud import POINT_SUFFIXES, read_points, voxelize_points
from uavnav.maps.presets import PRESETS, preset
from uavnav.maps.voxelize import VoxelConfig

Point = tuple[float, float, float]

#: Keys every map spec may hold, whatever its source.
COMMON_KEYS = ("source", "name", "start", "goal", "start_m", "goal_m", "cell_size", "origin")

#: Per source: the key that names its input, and the dataclass of its options.
SOURCES: dict[str, tuple[str, type | None]] = {
    "preset": ("preset", None),
    "npz": ("file", None),
    "npy": ("file", None),
    "heightmap": ("image", HeightmapConfig),
    "slices": ("images", SliceConfig),
    "ros": ("map", RosMapConfig),
    "random": ("seed", RandomMapConfig),
    "pointcloud": ("file", VoxelConfig),
    "mesh": ("file", VoxelConfig),
    "octomap": ("file", VoxelConfig),
}
#: Sources of metric data, gridded by :mod:`uavnav.maps.voxelize` (cell size, bounds, ...).
METRIC_SOURCES = ("pointcloud", "mesh", "octomap")
#: The suffixes each metric source reads (``.ply`` with faces is a mesh, without a cloud).
METRIC_SUFFIXES = {"pointcloud": POINT_SUFFIXES, "mesh": MESH_SUFFIXES, "octomap": OCTOMAP_SUFFIXES}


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


def _point_or_none(value: Any, name: str, where: str) -> Point | None:
    if value is None:
        return None
    expected = "3 numbers [x, y, z] (metres)"
    try:
        arr = real_array(value, name, expected).astype(float)
    except (MapError, OverflowError):
        raise MapError(f"{where}: {name} must be {expected}, got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise MapError(f"{where}: {name} must be {expected}, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


class Ends:
    """Start and goal as asked: each a cell, a metric point (``*_m``), or not given."""

    def __init__(
        self,
        where: str,
        start: Any = None,
        goal: Any = None,
        start_m: Any = None,
        goal_m: Any = None,
    ) -> None:
        self.start = _cell_or_none(start, "start", where)
        self.goal = _cell_or_none(goal, "goal", where)
        self.start_m = _point_or_none(start_m, "start_m", where)
        self.goal_m = _point_or_none(goal_m, "goal_m", where)
        for label in ("start", "goal"):
            if getattr(self, label) is not None and getattr(self, f"{label}_m") is not None:
                raise MapError(f"{where}: give {label} (a cell) or {label}_m (metres), not both")

    def over(self, base: Ends) -> Ends:
        """These ends where given, ``base``'s for the others (a command line over a spec)."""
        out = Ends("")
        for label in ("start", "goal"):
            mine = (getattr(self, label), getattr(self, f"{label}_m"))
            pick = (
                mine
                if any(v is not None for v in mine)
                else (
                    getattr(base, label),
                    getattr(base, f"{label}_m"),
                )
            )
            setattr(out, label, pick[0])
            setattr(out, f"{label}_m", pick[1])
        return out

    def cells(
        self,
        occupancy: np.ndarray,
        cell_size: Any,
        origin: Any,
        where: str,
        inflate: float = 0.0,
    ) -> tuple[Cell | None, Cell | None]:
        """(start, goal) as cells of this grid: metric points mapped to the cell holding them,
        each checked to be inside the grid and free."""
        size = np.asarray(1.0 if cell_size is None else cell_size, dtype=float) * np.ones(3)
        corner = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
        shape = np.asarray(occupancy.shape)
        after = f" after inflating obstacles by {inflate:g} m" if inflate else ""
        out: list[Cell | None] = []
        for label in ("start", "goal"):
            cell, point = getattr(self, label), getattr(self, f"{label}_m")
            if point is not None:
                index = np.floor((np.asarray(point) - corner) / size).astype(np.int64)
                if np.any(index < 0) or np.any(index >= shape):
                    top = corner + shape * size
                    box = ", ".join(f"{n} [{corner[i]:g}, {top[i]:g})" for i, n in enumerate("xyz"))
                    raise MapError(
                        f"{where}: {label}_m {_show_point(point)} is outside the grid's bounds "
                        f"({box})"
                    )
                cell = (int(index[0]), int(index[1]), int(index[2]))
                if occupancy[cell]:
                    raise MapError(
                        f"{where}: {label}_m {_show_point(point)} lies in cell {cell}, inside an "
                        f"obstacle{after}"
                    )
            elif (
                cell is not None
                and inflate
                and all(0 <= c < n for c, n in zip(cell, shape, strict=False))
            ) and occupancy[cell]:
                raise MapError(f"{where}: {label} {cell} is inside an obstacle{after}")
            out.append(cell)
        return out[0], out[1]


def _show_point(point: Point) -> str:
    return "(" + ", ".join(f"{v:g}" for v in point) + ")"


def _build(
    occupancy: np.ndarray,
    where: str,
    name: str,
    ends: Ends,
    cell_size: Any = None,
    origin: Any = None,
    inflate: float = 0.0,
) -> GridMap:
    try:  # checked before metric start/goal use them
        cell_size = None if cell_size is None else _as_cell_size(cell_size)
        origin = None if origin is None else _as_origin(origin)
    except MapError as err:
        raise MapError(f"{where}: {err}") from None
    start, goal = ends.cells(occupancy, cell_size, origin, where, inflate)
    for label, cell in (("start", start), ("goal", goal)):
        if cell is None:
            raise MapError(
                f"{where} carries no {label} cell; give {label}: [row, col, altitude] or "
                f"{label}_m: [x, y, z] in a map spec YAML, or --{label} r,c,a or "
                f"--{label}-m x,y,z"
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


def _override(grid: GridMap, where: str, ends: Ends | None = None, **changes: Any) -> GridMap:
    changes = {k: v for k, v in changes.items() if v is not None}
    try:
        if changes:
            grid = grid.replace(**changes)
        if ends is not None:
            start, goal = ends.cells(grid.occupancy, grid.cell_size, grid.origin, where)
            cells = {k: v for k, v in (("start", start), ("goal", goal)) if v is not None}
            if cells:
                grid = grid.replace(**cells)
    except MapError as exc:
        raise MapError(f"{where}: {exc}") from None
    return grid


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


def metric_kind(path: Path) -> str | None:
    """The metric source a file's suffix names (``.ply`` counts as a cloud here), or None."""
    suffix = path.suffix.lower()
    for kind, suffixes in METRIC_SUFFIXES.items():
        if suffix in suffixes:
            return kind
    return None


def load_metric(
    path: str | Path, kind: str | None = None, cfg: VoxelConfig | None = None
) -> tuple[Any, str]:
    """A point cloud, mesh or OctoMap gridded: (:class:`~uavnav.maps.images.MetricGrid`, the
    kind read). ``kind`` None: by suffix, a ``.ply`` with faces being a mesh."""
    path = Path(path)
    cfg = cfg or VoxelConfig()
    suffix = path.suffix.lower()
    by_suffix = kind is None
    if kind is None:
        kind = metric_kind(path)
    if kind is None or suffix not in METRIC_SUFFIXES[kind]:
        raise MapError(
            f"{kind or 'metric'} source {path}: expected a "
            f"{', '.join(METRIC_SUFFIXES.get(kind or '', POINT_SUFFIXES + MESH_SUFFIXES))} file, "
            f"got {suffix!r}"
        )
    if suffix == ".ply":
        vertices, triangles = read_ply(path)
        if by_suffix and triangles is not None:
            kind = "mesh"  # by suffix: a .ply with faces is a mesh
        if kind == "mesh":
            if triangles is None:
                raise MapError(f"mesh file {path} has no faces ({len(vertices)} vertices)")
            return voxelize_mesh(Mesh(vertices, triangles), cfg, f"mesh {path}"), kind
        finite = vertices[np.all(np.isfinite(vertices), axis=1)]
        return voxelize_points(finite, cfg, f"point cloud {path}"), kind
    if kind == "pointcloud":
        return voxelize_points(read_points(path), cfg, f"point cloud {path}"), kind
    if kind == "mesh":
        return voxelize_mesh(read_mesh(path), cfg, f"mesh {path}"), kind
    return voxelize_leaves(read_octomap(path), cfg, f"OctoMap {path}"), kind


def _refuse_voxels(voxels: VoxelConfig | None, where: str) -> None:
    given = voxels.given() if voxels is not None else []
    if given:
        raise MapError(
            f"{where}: {', '.join(given)} apply only to point clouds, meshes and OctoMaps "
            f"({', '.join(sorted(set(POINT_SUFFIXES + MESH_SUFFIXES + OCTOMAP_SUFFIXES)))})"
        )


def load_spec(
    path: str | Path,
    start: Cell | None = None,
    goal: Cell | None = None,
    *,
    start_m: Point | None = None,
    goal_m: Point | None = None,
    voxels: VoxelConfig | None = None,
) -> GridMap:
    """A map spec YAML (see the module docstring) as a validated map; the arguments override
    the spec's keys."""
    path = Path(path)
    data = _read_yaml(path)
    where = f"map spec {path}"
    source = data.get("source")
    if not isinstance(source, str) or source not in SOURCES:
        raise MapError(f"{where}: source must be one of {list(SOURCES)}, got {source!r}")
    input_key, cls = SOURCES[source]
    allowed = list(dict.fromkeys([*COMMON_KEYS, input_key, *_option_names(cls)]))
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise MapError(
            f"{where}: unknown key(s) {unknown} for source {source!r}; allowed: {allowed}"
        )
    if input_key not in data:
        raise MapError(f"{where}: source {source!r} needs key {input_key!r}")
    asked = Ends(where, start, goal, start_m, goal_m)
    spec_ends = Ends(
        where, data.get("start"), data.get("goal"), data.get("start_m"), data.get("goal_m")
    )
    ends = asked.over(spec_ends)
    name = str(data.get("name") or path.stem)
    value = data[input_key]
    common = {"cell_size": data.get("cell_size"), "origin": data.get("origin")}

    def file(key_value: Any) -> Path:
        if not isinstance(key_value, str) or not key_value:
            raise MapError(f"{where}: {input_key} must be a file name, got {key_value!r}")
        return path.parent / key_value

    if source in METRIC_SOURCES:
        if data.get("origin") is not None:
            raise MapError(
                f"{where}: origin is set by bounds for source {source!r} (the grid's corner "
                "is the bounds' minimum); remove origin"
            )
        cfg = _options(cls, data, where).merged(voxels)
        metric, _ = load_metric(file(value), source, cfg)
        return _build(
            metric.occupancy, where, name, ends, metric.cell_size, metric.origin,
            cfg.inflate or 0.0,
        )  # fmt: skip
    _refuse_voxels(voxels, where)
    if source == "preset":
        if not isinstance(value, str) or value not in PRESETS:
            raise MapError(f"{where}: preset must be one of {sorted(PRESETS)}, got {value!r}")
        grid = preset(value)
        return _override(grid, where, ends, name=name, **common)
    if source == "npz":
        grid = GridMap.load(file(value), name=name)
        return _override(grid, where, ends, **common)
    if source == "random":
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise MapError(f"{where}: seed must be a non-negative integer, got {value!r}")
        cfg = _options(cls, data, where)
        if ends.start_m is None and ends.goal_m is None:
            cfg = dataclasses.replace(cfg, start=ends.start, goal=ends.goal)
        grid = generate(cfg, value).replace(name=name)
        return _override(grid, where, ends, **common)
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
    return _build(occ, where, name, ends, **common)


def load_map(
    spec: str | Path,
    start: Cell | None = None,
    goal: Cell | None = None,
    *,
    start_m: Point | None = None,
    goal_m: Point | None = None,
    voxels: VoxelConfig | None = None,
) -> GridMap:
    """Any map source (see the module docstring). ``start``/``goal`` (cells) or
    ``start_m``/``goal_m`` (metres, mapped to the cell that holds them) override the source's;
    ``voxels`` (cell size, bounds, inflate, ground) grids a point cloud, mesh or OctoMap."""
    text = str(spec)
    where = f"map {text!r}"
    ends = Ends(where, start, goal, start_m, goal_m)
    if text in PRESETS:
        _refuse_voxels(voxels, where)
        return _override(preset(text), where, ends)
    path = Path(text)
    suffix = path.suffix.lower()
    if not os.path.exists(path):
        raise MapError(
            f"cannot read map {text!r}: no such file, and not a preset name {sorted(PRESETS)}"
        )
    data: dict[str, Any] = {}
    if suffix in (".yaml", ".yml") and not os.path.isdir(path):
        data = _read_yaml(path)
        if "source" in data:
            return load_spec(
                path, ends.start, ends.goal, start_m=ends.start_m, goal_m=ends.goal_m,
                voxels=voxels,
            )  # fmt: skip
    kind = metric_kind(path) if not os.path.isdir(path) else None
    if kind is not None:
        metric, kind = load_metric(path, None, voxels)
        label = {"pointcloud": "point cloud", "mesh": "mesh", "octomap": "OctoMap"}[kind]
        return _build(
            metric.occupancy, f"{label} {path}", path.stem, ends, metric.cell_size,
            metric.origin, (voxels.inflate if voxels else None) or 0.0,
        )  # fmt: skip
    _refuse_voxels(voxels, where)
    if os.path.isdir(path):
        return _build(load_slices(path), f"slice folder {path}", path.name, ends)
    if suffix == ".npz":
        return _override(GridMap.load(path), where, ends)
    if suffix == ".npy":
        return _build(load_npy(path), f"voxel file {path}", path.stem, ends)
    if suffix in (".yaml", ".yml"):
        if "image" in data and "resolution" in data:
            metric = load_ros_map(path)
            return _build(
                metric.occupancy,
                f"ROS map {path}",
                path.stem,
                ends,
                metric.cell_size,
                metric.origin,
            )
        raise MapError(
            f"map file {path} is neither a map spec (it needs a 'source' key) nor a ROS map "
            f"(it needs keys {list(ROS_REQUIRED_KEYS)})"
        )
    if suffix in IMAGE_SUFFIXES:
        if suffix in (".tif", ".tiff") and image_frames(path)[2] > 1:
            return _build(load_slices(path), f"slice stack {path}", path.stem, ends)
        return _build(load_heightmap(path), f"height map {path}", path.stem, ends)
    raise MapError(
        f"cannot read map {text!r}: expected a preset name {sorted(PRESETS)}, a .npz, .npy, "
        f"image ({', '.join(IMAGE_SUFFIXES)}), ROS .yaml or map-spec .yaml file, a folder, a "
        f"point cloud ({', '.join(POINT_SUFFIXES)}), a mesh ({', '.join(MESH_SUFFIXES)}) or an "
        f"OctoMap ({', '.join(OCTOMAP_SUFFIXES)})"
    )
