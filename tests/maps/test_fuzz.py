"""Fuzzing of every input reader: only uavnav's own errors may escape, and what loads is valid.

Each reader reachable through :func:`uavnav.maps.load_map` (``.npz``, ``.npy``, images, slice
stacks and folders, ROS ``.yaml`` + ``.pgm``, map-spec ``.yaml``, point clouds ``.ply``/``.pcd``/
``.las``/``.laz``, meshes ``.stl``/``.obj``/``.glb``, OctoMaps ``.bt``/``.ot``), the waypoint
reader of
``uavnav trajectory`` and the config YAML reader get random bytes, valid files cut at a random
length or with random bytes overwritten, random arrays under random keys and random YAML
mappings. A reader may only raise :class:`~uavnav.errors.MapError` /
:class:`~uavnav.errors.ConfigError` (maps), :class:`~uavnav.errors.TrajectoryError` (waypoints)
or :class:`~uavnav.errors.ConfigError` (config); any other exception fails the test.

The fast suite runs :data:`FAST_EXAMPLES` examples per reader (derandomised, so it is the same
every run); the ``slow`` variants run :data:`SLOW_EXAMPLES` with a fresh random seed.
"""

from __future__ import annotations

import copy
import io
import json
import math
import tempfile
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from PIL import Image

from uavnav.config.user_files import read_yaml
from uavnav.errors import ConfigError, MapError, MapWarning, TrajectoryError
from uavnav.maps import GridMap, load_map
from uavnav.maps.checks import MAX_CELLS
from uavnav.maps.spec import SOURCES, option_names
from uavnav.trajectory.waypoints_file import MAX_COORDINATE_M, read_waypoints

from .clouds import (
    box_mesh,
    box_surface_points,
    write_obj,
    write_pcd,
    write_pcd_compressed,
    write_ply_cloud,
    write_ply_mesh,
    write_stl,
)

FAST_EXAMPLES = 25
SLOW_EXAMPLES = 2000

_COMMON = {
    "deadline": None,
    "database": None,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
}
settings.register_profile(
    "uavnav-fuzz-fast", max_examples=FAST_EXAMPLES, derandomize=True, **_COMMON
)
settings.register_profile("uavnav-fuzz-slow", max_examples=SLOW_EXAMPLES, **_COMMON)
FAST = settings.get_profile("uavnav-fuzz-fast")
SLOW = settings.get_profile("uavnav-fuzz-slow")

#: Suffixes a random file is given, one per map reader.
MAP_SUFFIXES = (".npz", ".npy", ".png", ".pgm", ".tif", ".gif", ".bmp", ".jpg", ".yaml", ".ply",
                ".pcd", ".las", ".laz", ".stl", ".obj", ".glb", ".bt", ".ot")  # fmt: skip


def fuzz_test(*strategies: st.SearchStrategy) -> Callable:
    """Make a fast test and a ``slow`` one (``SLOW_EXAMPLES`` examples) from one body."""

    def wrap(body: Callable) -> tuple[Callable, Callable]:
        fast = FAST(given(*strategies)(body))
        slow = pytest.mark.slow(SLOW(given(*strategies)(body)))
        return fast, slow

    return wrap


# -- valid files to cut and corrupt ----------------------------------------------------------------
def _npz_bytes(arrays: dict[str, Any], compress: bool = True) -> bytes:
    """An .npz archive written member by member (any key, object arrays pickled)."""
    buffer = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buffer, "w", compression=method) as zf:
        for key, value in arrays.items():
            with zf.open(f"{key}.npy", "w", force_zip64=True) as handle:
                np.lib.format.write_array(handle, np.asanyarray(value), allow_pickle=True)
    return buffer.getvalue()


def _image_bytes(frames: list[np.ndarray], fmt: str, mode: str | None = None) -> bytes:
    images = [
        Image.fromarray(f) if mode is None else Image.fromarray(f).convert(mode) for f in frames
    ]
    buffer = io.BytesIO()
    if len(images) > 1:
        images[0].save(buffer, format=fmt, save_all=True, append_images=images[1:])
    else:
        images[0].save(buffer, format=fmt)
    return buffer.getvalue()


def _metric_files() -> dict[str, bytes]:
    """Small clouds, meshes and (when their writers are installed) LAS and OctoMap files."""
    boxes = np.array([[1.1, 0.7, 0.2, 2.3, 1.8, 1.4], [2.6, 2.2, 0.2, 3.7, 3.3, 2.3]])
    points = box_surface_points(boxes, step=0.5)
    vertices, triangles = box_mesh(boxes)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        write_ply_cloud(folder / "cloud.ply", points, binary=True)
        write_ply_cloud(folder / "text.ply", points, binary=False)
        write_pcd(folder / "cloud.pcd", points, "binary")
        write_pcd(folder / "text.pcd", points, "ascii")
        write_pcd_compressed(folder / "packed.pcd", points)
        write_stl(folder / "boxes.stl", vertices, triangles, binary=True)
        write_stl(folder / "text.stl", vertices, triangles, binary=False)
        write_obj(folder / "boxes.obj", vertices, triangles)
        write_ply_mesh(folder / "mesh.ply", vertices, triangles)
        try:
            import laspy

            las = laspy.LasData(laspy.LasHeader(point_format=3, version="1.2"))
            las.header.scales = [1e-3] * 3
            las.x, las.y, las.z = points[:, 0], points[:, 1], points[:, 2]
            las.write(str(folder / "cloud.las"))
        except ImportError:
            pass
        try:
            import pyoctomap

            tree = pyoctomap.OcTree(0.5)
            for p in points[::7]:
                tree.updateNode(p, True)
            tree.updateInnerOccupancy()
            tree.writeBinary(str(folder / "tree.bt"))
            tree.write(str(folder / "tree.ot"))
        except ImportError:
            pass
        return {p.name: p.read_bytes() for p in folder.iterdir()}


def _valid_files() -> dict[str, bytes]:
    rng = np.random.default_rng(0)
    occ = np.zeros((4, 5, 3), dtype=bool)
    occ[2, 1:4, :2] = True
    npy = io.BytesIO()
    np.save(npy, occ)
    gray = (rng.random((6, 7)) * 255).astype(np.uint8)
    gray[0, 0] = gray[5, 6] = 0
    pages = [(rng.random((6, 7)) > 0.7).astype(np.uint8) * 255 for _ in range(3)]
    for page in pages:
        page[0, 0] = page[5, 6] = 0
    plan = np.full((6, 7), 254, dtype=np.uint8)  # ROS: white is free, black occupied
    plan[1:3, 3:5] = 0
    plan[4, 5] = 128  # unknown
    pgm = f"P5\n{plan.shape[1]} {plan.shape[0]}\n255\n".encode() + plan.tobytes()
    npz = dict(
        occupancy=occ, start=[0, 0, 0], goal=[3, 4, 2], cell_size=[1.0, 2.0, 0.5], origin=[0, 0, 1]
    )
    return {
        "map.npz": _npz_bytes(npz),
        "stored.npz": _npz_bytes(npz, compress=False),
        "voxels.npy": npy.getvalue(),
        "height.png": _image_bytes([gray], "PNG"),
        "height16.png": _image_bytes([gray.astype(np.uint16) * 257], "PNG"),
        "colour.png": _image_bytes([gray], "PNG", "RGB"),
        "palette.png": _image_bytes([gray], "PNG", "P"),
        "map.pgm": pgm,
        "stack.tif": _image_bytes(pages, "TIFF"),
        "mixed.tif": _image_bytes([pages[0], gray[:4, :5], pages[1]], "TIFF"),
        "stack.gif": _image_bytes(pages, "GIF"),
        "height.bmp": _image_bytes([gray], "BMP"),
        "height.jpg": _image_bytes([gray], "JPEG"),
        "ros.yaml": (
            b"image: map.pgm\nresolution: 0.5\norigin: [1.0, -2.0, 0.0]\nnegate: 0\n"
            b"occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n"
        ),
        "spec.yaml": (
            b"source: heightmap\nimage: height.png\naltitudes: 4\nthreshold: 0.5\n"
            b"start: [0, 0, 3]\ngoal: [5, 6, 3]\ncell_size: [2.0, 2.0, 1.0]\n"
        ),
        "slices.yaml": (b"source: slices\nimages: stack.tif\nstart: [0, 0, 0]\ngoal: [5, 6, 0]\n"),
        "cloud.yaml": (
            b"source: pointcloud\nfile: cloud.pcd\ncell_size: 0.5\nbounds: [0, 0, 0, 4, 4, 3]\n"
            b"inflate: 0.3\nground: 0.1\nstart_m: [0.1, 0.1, 2.9]\ngoal_m: [3.9, 0.1, 2.9]\n"
        ),
        **_metric_files(),
    }


VALID = _valid_files()
#: Files every example's folder holds, so that a spec or ROS YAML can name a real input.
SUPPORT = ("map.npz", "voxels.npy", "height.png", "map.pgm", "stack.tif", "mixed.tif", "cloud.pcd",
           "boxes.stl")  # fmt: skip


def _folder(root: Path) -> Path:
    folder = Path(tempfile.mkdtemp(dir=root))
    for name in SUPPORT:
        (folder / name).write_bytes(VALID[name])
    return folder


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


# -- what may come back ----------------------------------------------------------------------------
def check_map_loads(source: Path | str, start: Any = None, goal: Any = None) -> GridMap | None:
    """load_map either raises MapError/ConfigError or returns a valid map."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MapWarning)  # an open mesh: it still loads
            grid = load_map(source, start=start, goal=goal)
    except (MapError, ConfigError) as exc:
        assert str(exc), "an error must say what is wrong"
        assert "Traceback" not in str(exc)
        return None
    assert isinstance(grid, GridMap)
    occ = grid.occupancy
    assert occ.dtype == np.bool_ and occ.ndim == 3 and 2 <= occ.size <= MAX_CELLS
    for cell in (grid.start, grid.goal):
        assert all(isinstance(v, int) and 0 <= v < s for v, s in zip(cell, occ.shape, strict=True))
        assert not occ[cell]
    assert grid.start != grid.goal
    assert all(math.isfinite(v) and v > 0 for v in grid.cell_size)
    assert all(math.isfinite(v) for v in grid.origin)
    return grid


_CELL = st.tuples(*[st.integers(0, 3)] * 3)
#: A --start/--goal override: mostly a cell near the corner (most test grids are 4 to 7 wide).
CELLS = st.one_of(_CELL, _CELL, _CELL, st.tuples(*[st.integers(-1, 9)] * 3), st.none())


# -- random bytes and cut or corrupted files -------------------------------------------------------
@fuzz_test(st.sampled_from(MAP_SUFFIXES), st.binary(max_size=600), CELLS, CELLS)
def _random_bytes(root: Path, suffix: str, data: bytes, start: Any, goal: Any) -> None:
    folder = _folder(root)
    path = folder / f"fuzz{suffix}"
    path.write_bytes(data)
    check_map_loads(path, start, goal)


test_fuzz_random_bytes, test_fuzz_random_bytes_slow = _random_bytes


def _mutations() -> st.SearchStrategy:
    """(name, bytes) of a valid file, cut at a random length and/or with bytes overwritten."""

    @st.composite
    def build(draw: st.DrawFn) -> tuple[str, bytes]:
        name = draw(st.sampled_from(sorted(VALID)))
        data = bytearray(VALID[name])
        if draw(st.booleans()):
            data = data[: draw(st.integers(0, len(data)))]
        for _ in range(draw(st.integers(0, 4))):
            if data:
                at = draw(st.integers(0, len(data) - 1))
                data[at] = draw(st.integers(0, 255))
        return name, bytes(data)

    return build()


@fuzz_test(_mutations(), CELLS, CELLS)
def _cut_files(root: Path, mutation: tuple[str, bytes], start: Any, goal: Any) -> None:
    name, data = mutation
    folder = _folder(root)
    path = folder / f"fuzz-{name}"
    path.write_bytes(data)
    check_map_loads(path, start, goal)


test_fuzz_cut_and_corrupted_files, test_fuzz_cut_and_corrupted_files_slow = _cut_files


@fuzz_test(st.sampled_from(["map.pgm", "height.png"]), st.integers(0, 10**6), st.binary(max_size=8))
def _cut_ros_image(root: Path, image: str, cut: int, junk: bytes) -> None:
    """A ROS YAML whose image is cut short or followed by junk."""
    folder = _folder(root)
    data = VALID[image]
    (folder / "ros-image").write_bytes(data[: cut % (len(data) + 1)] + junk)
    text = VALID["ros.yaml"].decode().replace("map.pgm", "ros-image")
    (folder / "ros.yaml").write_text(text)
    check_map_loads(folder / "ros.yaml", (0, 0, 0), (1, 1, 1))


test_fuzz_ros_image_cut, test_fuzz_ros_image_cut_slow = _cut_ros_image


# -- random arrays and keys ------------------------------------------------------------------------
DTYPES = st.sampled_from(
    ["bool", "int8", "uint8", "int16", "int64", "uint64", "float16", "float32", "float64",
     "complex64", "<U3", "S2", ">i4", "<f8"]
)  # fmt: skip
SHAPES = hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=4)


@st.composite
def any_array(draw: st.DrawFn) -> np.ndarray:
    if draw(st.integers(0, 9)) == 0:  # an object array: numpy pickles it
        items = draw(st.lists(st.one_of(st.integers(), st.text(max_size=3), st.none()), max_size=3))
        arr = np.empty(len(items), dtype=object)
        arr[:] = items
        return arr
    if draw(st.integers(0, 9)) == 0:  # a structured array
        return np.zeros(draw(st.integers(0, 3)), dtype=[("a", "i4"), ("b", "f8")])
    if draw(st.booleans()):  # a voxel-like array: 3D, bool or small integers
        dtype = draw(st.sampled_from(["bool", "uint8", "int64", ">i2"]))
        shape = hnp.array_shapes(min_dims=3, max_dims=3, min_side=1, max_side=4)
        return draw(
            hnp.arrays(
                dtype,
                shape,
                elements=st.integers(0, 1).map(bool) if dtype == "bool" else st.integers(0, 2),
            )
        )
    return draw(hnp.arrays(draw(DTYPES), SHAPES))


def _cell_array() -> st.SearchStrategy:
    return hnp.arrays(
        st.sampled_from(["int64", "int8", "uint8", "float64"]),
        st.sampled_from([(3,), (3,), (3,), (2,), (1, 3), ()]),
        elements=st.integers(0, 5),
    )


@st.composite
def npz_arrays(draw: st.DrawFn) -> dict[str, Any]:
    """Mostly the public keys, sometimes with valid-looking values, plus random keys."""
    arrays: dict[str, Any] = {}
    if draw(st.integers(0, 3)) > 0:  # a valid map, most of the time
        shape = draw(st.tuples(*[st.integers(1, 4)] * 3))
        occ = draw(hnp.arrays(np.bool_, shape))
        cells = [draw(st.tuples(*[st.integers(0, n - 1) for n in shape])) for _ in range(2)]
        if draw(st.integers(0, 4)) > 0:
            for cell in cells:
                occ[cell] = False
        dtype = draw(st.sampled_from(["int64", "uint8", "float64", ">i4"]))
        arrays = {
            "occupancy": occ,
            "start": np.array(cells[0], dtype),
            "goal": np.array(cells[1], dtype),
        }
        if draw(st.booleans()):
            arrays["cell_size"] = draw(st.floats(0.1, 5).map(np.float64))
        if draw(st.booleans()):
            arrays["origin"] = draw(hnp.arrays(np.float64, 3, elements=st.floats(-9, 9)))
    if draw(st.integers(0, 3)) == 0:
        arrays["start"] = draw(_cell_array())
        arrays["goal"] = draw(_cell_array())
    for key in ("occupancy", "start", "goal", "cell_size", "origin"):
        if draw(st.integers(0, 5)) == 0:
            arrays[key] = draw(any_array())
    if draw(st.integers(0, 3)) == 0:
        arrays["cell_size"] = draw(
            st.one_of(
                st.floats(allow_nan=True, allow_infinity=True).map(np.float64),
                st.sampled_from([np.array("1.5"), np.array(["a", "b", "c"]), np.array(b"1")]),
            )
        )
    if draw(st.integers(0, 4)) == 0:
        keys = st.text("abcxyz_/.", min_size=1, max_size=6)
        arrays.update(draw(st.dictionaries(keys, any_array(), max_size=2)))
    return arrays


@fuzz_test(npz_arrays(), st.booleans(), CELLS, CELLS)
def _npz_arrays(root: Path, arrays: dict[str, Any], compress: bool, start: Any, goal: Any) -> None:
    folder = _folder(root)
    path = folder / "fuzz.npz"
    path.write_bytes(_npz_bytes(arrays, compress))
    check_map_loads(path, start, goal)


test_fuzz_npz_arrays, test_fuzz_npz_arrays_slow = _npz_arrays


@fuzz_test(any_array(), CELLS, CELLS)
def _npy_arrays(root: Path, array: np.ndarray, start: Any, goal: Any) -> None:
    folder = _folder(root)
    path = folder / "fuzz.npy"
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, array, allow_pickle=True)
    path.write_bytes(buffer.getvalue())
    check_map_loads(path, start, goal)


test_fuzz_npy_arrays, test_fuzz_npy_arrays_slow = _npy_arrays


# -- random images and slice folders ---------------------------------------------------------------
@st.composite
def images(draw: st.DrawFn, size: tuple[int, int] | None = None) -> bytes:
    mode = draw(st.sampled_from(["L", "1", "RGB", "RGBA", "P", "I", "F", "LA", "I;16"]))
    height, width = size or (draw(st.integers(1, 6)), draw(st.integers(1, 6)))
    pixels = draw(hnp.arrays(np.uint8, (height, width)))
    if mode == "F":
        frame = Image.fromarray(draw(hnp.arrays(np.float32, (height, width))), mode="F")
    elif mode == "I;16":
        frame = Image.fromarray(pixels.astype(np.uint16) * 257)
    else:
        frame = Image.fromarray(pixels).convert(mode)
    fmt = draw(st.sampled_from(["PNG", "TIFF", "BMP", "GIF", "PPM"]))
    buffer = io.BytesIO()
    try:
        frame.save(buffer, format=fmt)
    except (OSError, ValueError, KeyError):  # that mode cannot be written in that format
        frame.convert("L").save(buffer, format=fmt)
    return buffer.getvalue()


@st.composite
def slice_stacks(draw: st.DrawFn) -> list[bytes]:
    """Slice files: mostly images of one size, sometimes junk, a folder or a different size."""
    size = (draw(st.integers(1, 5)), draw(st.integers(1, 5)))
    same = images(size)
    other = st.one_of(images(), st.binary(max_size=40), st.just(b"dir"))
    return draw(st.lists(st.one_of(same, same, same, other), min_size=0, max_size=4))


@fuzz_test(slice_stacks(), CELLS, CELLS)
def _slice_folders(root: Path, slices: list[bytes], start: Any, goal: Any) -> None:
    folder = Path(tempfile.mkdtemp(dir=root)) / "slices"
    folder.mkdir()
    for i, data in enumerate(slices):
        path = folder / f"s{i}.png"
        if data == b"dir":
            path.mkdir()  # a folder where a slice file is expected
        else:
            path.write_bytes(data)
    check_map_loads(folder, start, goal)


test_fuzz_slice_folders, test_fuzz_slice_folders_slow = _slice_folders


@fuzz_test(images(), st.sampled_from([".png", ".tif", ".bmp", ".gif", ".pgm"]), CELLS, CELLS)
def _random_images(root: Path, data: bytes, suffix: str, start: Any, goal: Any) -> None:
    folder = _folder(root)
    path = folder / f"fuzz{suffix}"
    path.write_bytes(data)
    check_map_loads(path, start, goal)


test_fuzz_random_images, test_fuzz_random_images_slow = _random_images


# -- random YAML mappings --------------------------------------------------------------------------
SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.sampled_from([10**30, -(10**400), 2**63, 2**64, 0, 1, -1]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.sampled_from(SUPPORT),
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=8,
)
SPEC_KEYS = sorted(
    {"source", "name", "start", "goal", "cell_size", "origin", "preset", "file", "image", "images",
     "map", "seed", "altitudes", "threshold", "scale", "levels", "invert", "obstacle_height",
     "unknown", "altitude_cell_size", "density", "column_weight", "box_weight", "voxel_weight",
     "column_footprint_min", "column_footprint_max", "column_height_min", "column_height_max",
     "box_size_min", "box_size_max", "min_distance_fraction", "carve", "start_m", "goal_m",
     "bounds", "inflate", "ground"}
)  # fmt: skip
#: Values typical of each key, so that many specs get past the first check.
KEY_VALUES: dict[str, st.SearchStrategy] = {
    "source": st.sampled_from([*SOURCES, "bogus"]),
    "preset": st.sampled_from(["paper", "city", "random", "nope"]),
    "file": st.sampled_from(
        ["map.npz", "voxels.npy", "height.png", "missing.npz", ".", "cloud.pcd", "boxes.stl"]
    ),
    "start_m": st.lists(st.floats(-1, 5), min_size=2, max_size=4),
    "goal_m": st.lists(st.floats(-1, 5), min_size=2, max_size=4),
    "bounds": st.lists(st.floats(-1, 5), min_size=5, max_size=7),
    "inflate": st.floats(-0.5, 1.5),
    "unknown": st.sampled_from(["free", "occupied", "obstacle", "maybe"]),  # octomap's and ROS's
    "ground": st.floats(-1, 3),
    "image": st.sampled_from(["height.png", "map.pgm", "map.npz", "stack.tif", "nope.png", "."]),
    "images": st.sampled_from(["stack.tif", "mixed.tif", ".", ["height.png", "map.pgm"], []]),
    "map": st.sampled_from(["ros.yaml", "spec.yaml", "map.pgm", "."]),
    "seed": st.integers(-2, 5),
    "start": st.lists(st.integers(-1, 6), min_size=2, max_size=4),
    "goal": st.lists(st.integers(-1, 6), min_size=2, max_size=4),
    "cell_size": st.one_of(st.floats(-1, 3), st.lists(st.floats(0, 3), max_size=4)),
    "origin": st.lists(st.floats(-10, 10), max_size=4),
    "altitudes": st.integers(-1, 12),
    "threshold": st.floats(-0.5, 1.5),
    "density": st.floats(0, 0.7),
}


@st.composite
def spec_mappings(draw: st.DrawFn) -> dict[Any, Any]:
    """Mostly a known source with its input key and some of its options, sometimes junk."""
    data: dict[Any, Any] = {}
    if draw(st.integers(0, 9)) > 0:
        source = draw(st.sampled_from(sorted(SOURCES)))
        data["source"] = source
        input_key, cls = SOURCES[source]
        if draw(st.integers(0, 9)) > 0:
            data[input_key] = draw(KEY_VALUES.get(input_key, VALUES))
        options = ["name", "start", "goal", "cell_size", "origin", *option_names(cls)]
        keys = draw(st.lists(st.sampled_from(options), max_size=5, unique=True))
    else:
        keys = draw(st.lists(st.sampled_from(SPEC_KEYS), max_size=8, unique=True))
    for key in keys:
        typical = KEY_VALUES.get(key)
        if typical is not None and draw(st.integers(0, 3)) > 0:
            data[key] = draw(typical)
        else:
            data[key] = draw(VALUES)
    if draw(st.integers(0, 4)) == 0:
        data.update(
            draw(st.dictionaries(st.one_of(st.text(max_size=5), st.integers()), VALUES, max_size=2))
        )
    if data.get("source") == "random":  # keep random maps small: their size is not under test
        data["shape"] = draw(st.lists(st.integers(1, 6), min_size=3, max_size=3))
        data["max_tries"] = draw(st.integers(0, 5))
    return data


def _dump(data: Any) -> str:
    return yaml.safe_dump(data, allow_unicode=True, sort_keys=False)


@fuzz_test(spec_mappings(), CELLS, CELLS)
def _spec_yaml(root: Path, data: dict[Any, Any], start: Any, goal: Any) -> None:
    folder = _folder(root)
    for name in ("ros.yaml", "spec.yaml"):
        (folder / name).write_bytes(VALID[name])
    path = folder / "fuzz.yaml"
    path.write_text(_dump(data))
    check_map_loads(path, start, goal)


test_fuzz_spec_yaml, test_fuzz_spec_yaml_slow = _spec_yaml


ROS_VALUES: dict[str, st.SearchStrategy] = {
    "image": st.sampled_from(["map.pgm", "height.png", "stack.tif", "voxels.npy", "nope.pgm", "."]),
    "resolution": st.one_of(st.floats(-1, 2), st.sampled_from([0, 10**400, "0.5"])),
    "origin": st.lists(st.one_of(st.floats(-5, 5), st.sampled_from([0, 10**400])), max_size=4),
    "negate": st.sampled_from([0, 1, 2, True, "no"]),
    "occupied_thresh": st.floats(-0.5, 1.5),
    "free_thresh": st.floats(-0.5, 1.5),
    "mode": st.sampled_from(["trinary", "scale", "raw", "bogus"]),
}


#: The valid ROS map YAML, parsed once (each example mutates a copy of it).
ROS_BASE: dict[Any, Any] = yaml.safe_load(VALID["ros.yaml"])


@st.composite
def ros_mappings(draw: st.DrawFn) -> dict[Any, Any]:
    data = copy.deepcopy(ROS_BASE)
    for key in draw(st.lists(st.sampled_from(sorted(ROS_VALUES)), max_size=7, unique=True)):
        action = draw(st.integers(0, 4))
        if action == 0:
            del data[key]
        elif action == 1:
            data[key] = draw(VALUES)
        else:
            data[key] = draw(ROS_VALUES[key])
    data.update(draw(st.dictionaries(st.text(max_size=5), VALUES, max_size=1)))
    data.pop("source", None)
    return data


@fuzz_test(ros_mappings(), CELLS, CELLS)
def _ros_yaml(root: Path, data: dict[Any, Any], start: Any, goal: Any) -> None:
    folder = _folder(root)
    path = folder / "fuzz.yaml"
    path.write_text(_dump(data))
    check_map_loads(path, start, goal)


test_fuzz_ros_yaml, test_fuzz_ros_yaml_slow = _ros_yaml


@fuzz_test(st.text(max_size=200), st.sampled_from(["spec.yaml", "ros.yaml"]), st.integers(0, 200))
def _yaml_text(root: Path, text: str, base: str, at: int) -> None:
    """Random text spliced into a valid spec or ROS YAML."""
    folder = _folder(root)
    valid = VALID[base].decode()
    at = at % (len(valid) + 1)
    path = folder / "fuzz.yaml"
    path.write_text(valid[:at] + text + valid[at:], encoding="utf-8", errors="surrogatepass")
    check_map_loads(path, (0, 0, 0), (1, 1, 1))


test_fuzz_yaml_text, test_fuzz_yaml_text_slow = _yaml_text


# -- waypoint files --------------------------------------------------------------------------------
def check_waypoints(path: Path) -> np.ndarray | None:
    try:
        points = read_waypoints(path)
    except TrajectoryError as exc:
        assert str(path) in str(exc)
        return None
    assert points.ndim == 2 and points.shape[1] == 3 and points.shape[0] >= 2
    assert np.all(np.isfinite(points)) and np.all(np.abs(points) <= MAX_COORDINATE_M)
    return points


NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**3), 10**3),
    st.sampled_from([1e12, -1e7, 10**400, 2**63]),
)
JSON_ROWS = st.lists(
    st.one_of(
        st.lists(NUMBERS, min_size=3, max_size=3),
        st.lists(NUMBERS, max_size=5),
        st.lists(st.one_of(NUMBERS, st.text(max_size=3), st.none(), st.booleans()), max_size=4),
        VALUES,
    ),
    max_size=5,
)
JSON_DOCS = st.one_of(
    JSON_ROWS,
    st.fixed_dictionaries({"waypoints_m": JSON_ROWS}),
    st.fixed_dictionaries({"waypoints": JSON_ROWS}),
    st.lists(
        st.fixed_dictionaries({"label": st.text(max_size=3), "waypoints_m": JSON_ROWS}),
        min_size=1,
        max_size=2,
    ),
    VALUES,
)
CSV_FIELDS = st.one_of(
    NUMBERS.map(str), st.sampled_from(["x", "y", "z", "", " 1 ", "nan", "inf", "1e400", "# c"])
)
CSV_TEXT = st.lists(st.lists(CSV_FIELDS, max_size=5).map(",".join), max_size=6).map("\n".join)


@fuzz_test(
    st.one_of(
        st.tuples(st.just(".json"), JSON_DOCS.map(lambda d: json.dumps(d).encode())),
        st.tuples(st.just(".csv"), CSV_TEXT.map(str.encode)),
        st.tuples(st.sampled_from([".csv", ".json", ".txt"]), st.binary(max_size=200)),
    )
)
def _waypoints(root: Path, case: tuple[str, bytes]) -> None:
    suffix, data = case
    path = Path(tempfile.mkdtemp(dir=root)) / f"waypoints{suffix}"
    path.write_bytes(data)
    check_waypoints(path)


test_fuzz_waypoints, test_fuzz_waypoints_slow = _waypoints


# -- config YAML -----------------------------------------------------------------------------------
@fuzz_test(
    st.one_of(
        st.binary(max_size=200),
        st.text(max_size=200).map(lambda t: t.encode("utf-8", "surrogatepass")),
        VALUES.map(lambda v: _dump(v).encode()),
        st.dictionaries(st.text(max_size=5), VALUES, max_size=4).map(lambda v: _dump(v).encode()),
    )
)
def _config_yaml(root: Path, data: bytes) -> None:
    path = Path(tempfile.mkdtemp(dir=root)) / "config.yaml"
    path.write_bytes(data)
    try:
        out = read_yaml(path)
    except ConfigError as exc:
        assert str(path) in str(exc)
        return
    assert isinstance(out, dict) and all(isinstance(k, str) for k in out)


test_fuzz_config_yaml, test_fuzz_config_yaml_slow = _config_yaml
