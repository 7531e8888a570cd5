"""Regression tests: each bad map input found by review or fuzzing raises a MapError/ConfigError
that names the file and the field, never a raw traceback from numpy, PIL or PyYAML."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from uavnav.cli import main
from uavnav.errors import ConfigError, MapError
from uavnav.maps import load_map
from uavnav.maps.checks import MAX_CELLS, check_size
from uavnav.maps.grid import GridMap
from uavnav.maps.image_grids import load_slices
from uavnav.maps.presets import paper
from uavnav.maps.ros_map import load_ros_map, read_ros_yaml

from .conftest import write_pgm, write_png
from .test_images import ROS_YAML

CELLS = {"start": (0, 0, 0), "goal": (1, 1, 1)}


def _occ() -> np.ndarray:
    return np.zeros((3, 3, 3), dtype=bool)


# -- defect 1: object and string arrays in a .npz --------------------------------------------------
@pytest.mark.parametrize("key", ["cell_size", "origin", "start", "goal"])
def test_npz_object_array_names_the_key(tmp_path, key):
    arrays = {"occupancy": _occ(), "start": [0, 0, 0], "goal": [1, 1, 1]}
    arrays[key] = np.array([1.0, "a", None], dtype=object)
    np.savez(tmp_path / "m.npz", **arrays)
    with pytest.raises(MapError, match=rf"m\.npz: key '{key}' must be .*Python objects") as info:
        GridMap.load(tmp_path / "m.npz")
    assert "allow_pickle" not in str(info.value)


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        ("cell_size", np.array("1.5"), "one float or three"),
        ("origin", np.array(["a", "b", "c"]), "3 floats"),
        ("start", np.array(["0", "0", "0"]), "3 integers"),
        ("cell_size", np.array([1.0, 2.0, 3.0, 4.0]), "shape"),
    ],
)
def test_npz_string_or_wrong_size_arrays_are_refused(tmp_path, key, value, expected):
    arrays = {"occupancy": _occ(), "start": [0, 0, 0], "goal": [1, 1, 1], key: value}
    np.savez(tmp_path / "m.npz", **arrays)
    with pytest.raises(MapError, match=rf"key '{key}' must be {expected}|{expected}"):
        GridMap.load(tmp_path / "m.npz")


def test_npz_occupancy_dtype_and_size_are_checked_from_the_header(tmp_path):
    np.savez(
        tmp_path / "u8.npz", occupancy=_occ().astype(np.uint8), start=[0, 0, 0], goal=[1, 1, 1]
    )
    with pytest.raises(MapError, match=r"key 'occupancy' must be a bool array.*uint8"):
        GridMap.load(tmp_path / "u8.npz")
    big = np.lib.format.open_memmap(tmp_path / "big.npy", mode="w+", dtype=bool, shape=(300,) * 3)
    del big
    import zipfile

    with zipfile.ZipFile(tmp_path / "big.npz", "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.write(tmp_path / "big.npy", "occupancy.npy")
        zf.writestr("start.npy", _npy_bytes(np.array([0, 0, 0])))
        zf.writestr("goal.npy", _npy_bytes(np.array([1, 1, 1])))
    with pytest.raises(MapError, match=r"key 'occupancy'.*27,000,000 cells"):
        GridMap.load(tmp_path / "big.npz")


def _npy_bytes(arr: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, arr)
    return buffer.getvalue()


# -- defect 2: a file that is not a NumPy file -----------------------------------------------------
def test_text_file_named_npz_says_it_is_not_an_archive(tmp_path):
    (tmp_path / "m.npz").write_text("occupancy: [1, 2]\n")
    with pytest.raises(
        MapError, match=r"m\.npz is not a readable \.npz archive.*text file"
    ) as info:
        load_map(tmp_path / "m.npz")
    assert "pickle" not in str(info.value)
    (tmp_path / "b.npz").write_bytes(b"\xde\xad\xbe\xef" * 4)
    with pytest.raises(MapError, match=r"starts with bytes b'\\xde\\xad"):
        load_map(tmp_path / "b.npz")


def test_text_file_named_npy_says_it_is_not_an_array(tmp_path):
    (tmp_path / "v.npy").write_text("0,1,0\n")
    with pytest.raises(MapError, match=r"v\.npy is not a \.npy array: it is a text file") as info:
        load_map(tmp_path / "v.npy", **CELLS)
    assert "pickle" not in str(info.value)


def test_npy_and_npz_swapped_are_named(tmp_path):
    (tmp_path / "m.npz").write_bytes(_npy_bytes(_occ()))
    with pytest.raises(MapError, match=r"holds a single \.npy array, not a \.npz archive"):
        load_map(tmp_path / "m.npz")
    paper().save(tmp_path / "p.npz")
    (tmp_path / "p.npy").write_bytes((tmp_path / "p.npz").read_bytes())
    with pytest.raises(MapError, match=r"p\.npy is a zip archive \(a \.npz map\?\)"):
        load_map(tmp_path / "p.npy", **CELLS)


@pytest.mark.parametrize("suffix", [".npz", ".npy", ".png", ".yaml"])
def test_zero_byte_files(tmp_path, suffix):
    path = tmp_path / f"empty{suffix}"
    path.write_bytes(b"")
    with pytest.raises(MapError, match=r"empty|must hold a mapping"):
        load_map(path, **CELLS)


def test_truncated_npz_and_npy(tmp_path):
    paper().save(tmp_path / "p.npz")
    data = (tmp_path / "p.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(MapError, match=r"cut\.npz is a truncated or corrupt \.npz archive"):
        load_map(tmp_path / "cut.npz")
    (tmp_path / "cut.npy").write_bytes(_npy_bytes(_occ())[:-5])
    with pytest.raises(MapError, match=r"cut\.npy is truncated: its header declares 27 bytes"):
        load_map(tmp_path / "cut.npy", **CELLS)


@pytest.mark.parametrize(
    ("array", "message"),
    [
        (np.array([[[None]]], dtype=object), "Python objects"),
        (np.zeros((2, 2, 2), dtype=np.complex64), "complex64"),
        (np.zeros((2, 2, 2), dtype="<U1"), "strings"),
        (np.zeros((2, 2, 2, 2), dtype=bool), "4D array"),
    ],
)
def test_npy_wrong_dtype_or_ndim(tmp_path, array, message):
    np.save(tmp_path / "v.npy", array, allow_pickle=True)
    with pytest.raises(MapError, match=message):
        load_map(tmp_path / "v.npy", **CELLS)


def test_folder_where_a_file_is_expected(tmp_path):
    (tmp_path / "m.npz").mkdir()
    with pytest.raises(MapError, match=r"m\.npz is a folder"):
        GridMap.load(tmp_path / "m.npz")
    spec = tmp_path / "s.yaml"
    spec.write_text("source: npy\nfile: .\nstart: [0, 0, 0]\ngoal: [1, 1, 1]\n")
    with pytest.raises(MapError, match=r"is a folder, not a .npy file"):
        load_map(spec)


# -- defect 3 and 4: map-spec and ROS YAML: not UTF-8, repeated keys, other types ------------------
def test_spec_yaml_not_utf8(tmp_path):
    (tmp_path / "s.yaml").write_bytes(b"source: preset\npreset: p\xe4per\n")
    with pytest.raises(MapError, match=r"s\.yaml is not UTF-8 text \(byte 0xe4 at offset 24\)"):
        load_map(tmp_path / "s.yaml")


def test_spec_yaml_repeated_key_names_key_and_line(tmp_path):
    (tmp_path / "s.yaml").write_text(
        "source: preset\npreset: paper\nstart: [0, 0, 0]\nstart: [1, 1, 1]\n"
    )
    with pytest.raises(
        MapError, match=r"line 4, column 1: duplicate key 'start' \(first given on line 3\)"
    ):
        load_map(tmp_path / "s.yaml")


def test_ros_yaml_not_utf8_and_repeated_key(tmp_path):
    write_pgm(tmp_path / "map.pgm", np.full((3, 4), 254))
    (tmp_path / "ros.yaml").write_bytes(ROS_YAML.encode() + b"# caf\xe9\n")
    with pytest.raises(MapError, match=r"ROS map file .*ros\.yaml is not UTF-8 text"):
        read_ros_yaml(tmp_path / "ros.yaml")
    (tmp_path / "ros.yaml").write_text(ROS_YAML + "negate: 1\n")
    with pytest.raises(MapError, match=r"duplicate key 'negate'"):
        load_ros_map(tmp_path / "ros.yaml")


@pytest.mark.parametrize(
    ("body", "exc", "message"),
    [
        ("source: [npz]\n", MapError, r"source must be one of .*got \['npz'\]"),
        ("source: preset\npreset: {a: 1}\n", MapError, "preset must be one of"),
        (
            "source: preset\npreset: paper\nstart: [1, [2], 3]\n",
            MapError,
            "start must be 3 integers",
        ),
        (
            "source: preset\npreset: paper\ngoal: [.inf, 0, 0]\n",
            MapError,
            "goal must be 3 integers",
        ),
        (
            "source: preset\npreset: paper\ncell_size: [1, a, 2]\n",
            MapError,
            "cell_size must be .*strings",
        ),
        (
            "source: preset\npreset: paper\norigin: {x: 1}\n",
            MapError,
            "origin must be 3 finite floats",
        ),
        # found by the slow fuzz: cell size and origin are checked before metric ends use them
        ("source: heightmap\nimage: h.png\ncell_size: []\n", MapError, "cell_size must be"),
        (
            "source: heightmap\nimage: h.png\ncell_size: 0[2.0, 2.0, 1.0]\n",
            MapError,
            "cell_size must be",
        ),
        ("source: heightmap\nimage: h.png\norigin: []\n", MapError, "origin must be"),
        ("source: preset\n1: 2\n", MapError, "key 1 must be a string"),
        (
            "source: heightmap\nimage: h.png\naltitudes: .inf\n",
            ConfigError,
            "altitudes must be an integer, got inf",
        ),
        (
            "source: random\nseed: 1\ndensity: 1" + "0" * 400 + "\n",
            ConfigError,
            "density must be a number",
        ),
        (
            "source: random\nseed: 1\nshape: '[1, 2'\n",
            ConfigError,
            r"shape must be a list like \[1, 2\]",
        ),
        ("source: preset\npreset: paper\nwhen: 2024-13-45\n", MapError, "line 3.*bad date"),
    ],
)
def test_spec_values_of_the_wrong_type(tmp_path, body, exc, message):
    write_png(tmp_path / "h.png", np.zeros((3, 3), dtype=np.uint8))
    (tmp_path / "s.yaml").write_text(body)
    with pytest.raises(exc, match=message):
        load_map(tmp_path / "s.yaml")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ("resolution: 1" + "0" * 400, "resolution must be a positive number"),
        ("origin: [1" + "0" * 400 + ", 0, 0]", r"origin must be \[x, y, yaw\]"),
        ("origin: [true, 0, 0]", r"origin must be \[x, y, yaw\]"),
        ("occupied_thresh: 1" + "0" * 400, "occupied_thresh must be in"),
        ("image: .", "is a folder"),
    ],
)
def test_ros_yaml_bad_fields(tmp_path, change, message):
    write_pgm(tmp_path / "map.pgm", np.full((3, 4), 254))
    key = change.split(":")[0]
    lines = [line for line in ROS_YAML.splitlines() if not line.startswith(f"{key}:")]
    (tmp_path / "ros.yaml").write_text("\n".join([*lines, change]) + "\n")
    with pytest.raises(MapError, match=message):
        load_map(tmp_path / "ros.yaml", **CELLS)


# -- defect 6: the size cap's message --------------------------------------------------------------
def test_size_cap_message_states_cells_cap_and_memory_consistently():
    with pytest.raises(MapError) as info:
        check_size((300, 300, 300), "voxel file v.npy")
    text = str(info.value)
    assert "27,000,000 cells" in text and f"cap of {MAX_CELLS:,}" in text
    # 24 GiB for 16,000,000 cells, so 27,000,000 cells need 27/16 × 24 = 40.5 GiB.
    assert "24 GiB for 16,000,000 cells" in text and "about 40.5 GiB" in text
    assert "0.6 GiB" not in text


def test_size_cap_of_an_absurd_shape_is_a_map_error_not_an_overflow():
    """Found by the spec fuzz: a cell size of 2e-303 m gives shapes of ~10^300 cells a side,
    whose memory as a float overflows; the message gives such numbers as powers of ten."""
    with pytest.raises(MapError) as info:
        check_size((10**300, 10**300, 10**300))
    text = str(info.value)
    assert "shape (~10^300, ~10^300, ~10^300) has ~10^900 cells" in text
    assert "would need about ~10^8" in text and len(text) < 400


# -- defect 7: images ------------------------------------------------------------------------------
def _png_bytes(pixels: np.ndarray, fmt: str = "PNG", **kwargs) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format=fmt, **kwargs)
    return buffer.getvalue()


def test_truncated_png_and_tiff(tmp_path):
    pixels = (np.arange(400).reshape(20, 20) % 256).astype(np.uint8)
    data = _png_bytes(pixels)
    (tmp_path / "cut.png").write_bytes(data[: len(data) - 30])
    with pytest.raises(MapError, match=r"cut\.png cannot be decoded .*truncated"):
        load_map(tmp_path / "cut.png", **CELLS)
    frames = [Image.fromarray(pixels), Image.fromarray(255 - pixels)]
    buffer = io.BytesIO()
    frames[0].save(buffer, format="TIFF", save_all=True, append_images=frames[1:])
    data = buffer.getvalue()
    for cut in (len(data) - 10, len(data) // 2, 40):
        (tmp_path / "cut.tif").write_bytes(data[:cut])
        with pytest.raises(MapError, match=r"image file .*cut\.tif"):
            load_map(tmp_path / "cut.tif", **CELLS)


def test_text_file_named_png(tmp_path):
    (tmp_path / "h.png").write_text("not an image\n")
    with pytest.raises(MapError, match=r"h\.png is not a readable image .*text file"):
        load_map(tmp_path / "h.png", **CELLS)


def test_slice_folder_of_mixed_sizes_and_with_a_subfolder(tmp_path):
    folder = tmp_path / "slices"
    folder.mkdir()
    write_png(folder / "s0.png", np.zeros((3, 4), dtype=np.uint8))
    write_png(folder / "s1.png", np.zeros((4, 4), dtype=np.uint8))
    with pytest.raises(MapError, match=r"every slice must have the same size"):
        load_slices(folder)
    (folder / "s1.png").unlink()
    (folder / "s2.png").mkdir()  # a folder that looks like an image is not a slice
    assert load_slices(folder).shape == (3, 4, 1)


def test_cli_prints_one_line_for_a_bad_map(tmp_path, capsys):
    (tmp_path / "m.npz").write_text("hello")
    with pytest.raises(SystemExit) as info:
        main(["map", "check", str(tmp_path / "m.npz")])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: map file") and "\n" not in err and "Traceback" not in err


def test_unhashable_preset_name_is_a_map_error():
    from uavnav.maps.presets import preset

    with pytest.raises(MapError, match=r"unknown map preset \[1\]"):
        preset([1])  # type: ignore[arg-type]


def test_max_tries_is_bounded() -> None:
    from uavnav.maps.generate import MAX_TRIES, RandomMapConfig

    RandomMapConfig(max_tries=MAX_TRIES)
    with pytest.raises(ConfigError, match=r"max_tries must be an integer in 1\.\.10000"):
        RandomMapConfig(max_tries=MAX_TRIES + 1)
