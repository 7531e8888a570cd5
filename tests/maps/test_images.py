"""Height maps, slice stacks and ROS map_server maps, against hand-worked voxels."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from uavnav.errors import MapError
from uavnav.maps.image_grids import HeightmapConfig, SliceConfig, load_heightmap, load_slices
from uavnav.maps.ros_map import RosMapConfig, load_ros_map

from .conftest import write_pgm, write_png, write_png_header

# v = pixel / 255:        0     .502   1          .118  .251  .784
PIXELS = np.array([[0, 128, 255], [30, 64, 200]], dtype=np.uint8)


@pytest.mark.parametrize(
    ("options", "heights"),
    [
        # ⌊4v + ½⌋, at least 1 above the threshold, 0 below it
        ({}, [[0, 2, 4], [1, 1, 3]]),
        # v rounded to halves first: .502→.5, .118→0 (but above threshold: 1), .251→.5, .784→1
        ({"levels": 2}, [[0, 2, 4], [1, 2, 4]]),
        # dark is tall: 1−v = 1, .498, 0, .882, .749, .216
        ({"invert": True}, [[4, 2, 0], [4, 3, 1]]),
        # white is 8 cells tall, clipped to the 4 altitudes
        ({"scale": 8}, [[0, 4, 4], [1, 2, 4]]),
        # everything under 0.3 is ground
        ({"threshold": 0.3}, [[0, 2, 4], [0, 0, 3]]),
    ],
)
def test_heightmap_extrudes_hand_worked_heights(tmp_path, options, heights):
    path = write_png(tmp_path / "h.png", PIXELS)
    occ = load_heightmap(path, HeightmapConfig(**{"altitudes": 4, "threshold": 0.1, **options}))
    assert occ.shape == (2, 3, 4) and occ.dtype == bool
    expected = np.zeros((2, 3, 4), dtype=bool)
    for (r, c), h in np.ndenumerate(np.array(heights)):
        expected[r, c, :h] = True
    assert np.array_equal(occ, expected)


def test_heightmap_reads_16_bit_and_colour(tmp_path):
    sixteen = write_png(tmp_path / "h16.png", np.array([[0, 32768, 65535]], dtype=np.uint16))
    occ = load_heightmap(sixteen, HeightmapConfig(altitudes=4))
    assert occ.sum(axis=2).tolist() == [[0, 2, 4]]
    rgb = np.zeros((1, 2, 3), dtype=np.uint8)
    rgb[0, 1] = 255  # white
    occ = load_heightmap(write_png(tmp_path / "rgb.png", rgb), HeightmapConfig(altitudes=3))
    assert occ.sum(axis=2).tolist() == [[0, 3]]


def test_unreadable_empty_and_huge_images_are_refused(tmp_path):
    (tmp_path / "empty.png").write_bytes(b"")
    with pytest.raises(MapError, match=r"empty.png is empty"):
        load_heightmap(tmp_path / "empty.png")
    (tmp_path / "text.png").write_text("hello")
    with pytest.raises(MapError, match=r"text.png is not a readable image"):
        load_heightmap(tmp_path / "text.png")
    with pytest.raises(MapError, match="does not exist"):
        load_heightmap(tmp_path / "nope.png")
    # 2000×2000 px × 15 altitudes = 60 M cells: refused from the header, nothing decoded
    big = write_png_header(tmp_path / "big.png", 2000, 2000)
    with pytest.raises(MapError, match="60,000,000 cells"):
        load_heightmap(big, HeightmapConfig(altitudes=15))
    huge = write_png_header(tmp_path / "huge.png", 20000, 20000)
    with pytest.raises(MapError, match=r"huge\.png is too large"):
        load_heightmap(huge, HeightmapConfig(altitudes=15))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"altitudes": 0}, "altitudes"),
        ({"threshold": 1.5}, "threshold"),
        ({"scale": -1.0}, "scale"),
        ({"levels": 0}, "levels"),
    ],
)
def test_heightmap_options_are_validated(options, message):
    with pytest.raises(MapError, match=message):
        HeightmapConfig(**options)


# Three 2×2 slices, ground first; white (255) is an obstacle.
SLICES = [
    np.array([[255, 255], [255, 0]], dtype=np.uint8),
    np.array([[255, 0], [0, 0]], dtype=np.uint8),
    np.array([[0, 0], [0, 200]], dtype=np.uint8),
]
EXPECTED = np.stack([s >= 128 for s in SLICES], axis=2)


def test_slice_stack_from_list_folder_and_tiff(tmp_path):
    folder = tmp_path / "stack"
    folder.mkdir()
    # natural order: s2 before s10, whatever the file listing order
    names = ["s1.png", "s2.png", "s10.png"]
    files = [write_png(folder / n, s) for n, s in zip(names, SLICES, strict=True)]
    (folder / "notes.txt").write_text("ignored")
    assert np.array_equal(load_slices(files), EXPECTED)
    assert np.array_equal(load_slices(folder), EXPECTED)
    tiff = tmp_path / "stack.tif"
    pages = [Image.fromarray(s) for s in SLICES]
    pages[0].save(tiff, save_all=True, append_images=pages[1:])
    assert np.array_equal(load_slices(tiff), EXPECTED)
    assert np.array_equal(load_slices(files, SliceConfig(invert=True)), ~EXPECTED)


def test_slice_stack_errors_name_the_file(tmp_path):
    a = write_png(tmp_path / "a.png", SLICES[0])
    b = write_png(tmp_path / "b.png", np.zeros((3, 2), dtype=np.uint8))
    with pytest.raises(MapError, match=r"slice .*b.png is 2×3 pixels but .*a.png is 2×2"):
        load_slices([a, b])
    (tmp_path / "none").mkdir()
    with pytest.raises(MapError, match="holds no image files"):
        load_slices(tmp_path / "none")
    with pytest.raises(MapError, match="empty"):
        load_slices([])


# map_server PGM, 3 rows × 4 columns: 0 = black = occupied, 254 = free, 205 = unknown.
ROS_PIXELS = [[0, 254, 254, 254], [254, 205, 254, 254], [254, 254, 254, 0]]
ROS_YAML = (
    "image: floor.pgm\nresolution: 0.5\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\n"
    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
)


def _ros(tmp_path, yaml_text=ROS_YAML):
    write_pgm(tmp_path / "floor.pgm", ROS_PIXELS)
    path = tmp_path / "floor.yaml"
    path.write_text(yaml_text)
    return path


def test_ros_map_hand_worked(tmp_path):
    grid = load_ros_map(_ros(tmp_path), RosMapConfig(altitudes=3, obstacle_height=2))
    # grid row = x = image column; grid col = y counted up from the image's bottom row
    plan = np.zeros((4, 3), dtype=bool)
    plan[0, 2] = True  # pixel (row 0, col 0): top-left → x index 0, y index 2
    plan[3, 0] = True  # pixel (row 2, col 3): bottom-right → x index 3, y index 0
    plan[1, 1] = True  # the unknown pixel (row 1, col 1), an obstacle by default
    assert grid.occupancy.shape == (4, 3, 3)
    assert np.array_equal(grid.occupancy[:, :, 0], plan)
    assert np.array_equal(grid.occupancy[:, :, 1], plan)
    assert not grid.occupancy[:, :, 2].any()  # columns are 2 cells tall
    assert grid.cell_size == (0.5, 0.5, 0.5) and grid.origin == (-1.0, 2.0, 0.0)
    # pixel (row 2, col 3) has its centre at x = −1 + 3.5·0.5, y = 2 + 0.5·0.5 in ROS's frame
    from uavnav.maps.grid import GridMap

    g = GridMap(grid.occupancy, (0, 0, 2), (2, 2, 2), grid.cell_size, grid.origin)
    assert np.allclose(g.to_metric((3, 0, 0))[:2], (0.75, 2.25))


def test_ros_map_unknown_free_and_negate(tmp_path):
    free_unknown = load_ros_map(_ros(tmp_path), RosMapConfig(altitudes=1, unknown="free"))
    assert free_unknown.occupancy[:, :, 0].sum() == 2 and not free_unknown.occupancy[1, 1, 0]
    negated = load_ros_map(
        _ros(tmp_path, ROS_YAML.replace("negate: 0", "negate: 1")), RosMapConfig(altitudes=1)
    )
    # p = x/255: the black pixels are now free, 254 and 205 occupied
    assert negated.occupancy[:, :, 0].sum() == 10
    assert not negated.occupancy[0, 2, 0] and not negated.occupancy[3, 0, 0]


@pytest.mark.parametrize(
    ("yaml_text", "message"),
    [
        (ROS_YAML.replace("free_thresh: 0.196\n", ""), r"lacks key\(s\) \['free_thresh'\]"),
        (ROS_YAML + "colour: red\n", r"unknown key\(s\) \['colour'\]"),
        (ROS_YAML.replace("resolution: 0.5", "resolution: -0.5"), "resolution"),
        (ROS_YAML.replace("[-1.0, 2.0, 0.0]", "[-1.0, 2.0, 0.5]"), "yaw"),
        (ROS_YAML.replace("[-1.0, 2.0, 0.0]", "[-1.0, 2.0]"), "origin"),
        (ROS_YAML.replace("negate: 0", "negate: 2"), "negate"),
        (ROS_YAML.replace("free_thresh: 0.196", "free_thresh: 0.9"), "free_thresh"),
        (ROS_YAML + "mode: fancy\n", "mode"),
        (ROS_YAML.replace("floor.pgm", "missing.pgm"), r"missing.pgm \(key 'image'\)"),
        ("- just\n- a list\n", "mapping"),
    ],
)
def test_ros_yaml_errors_name_file_and_key(tmp_path, yaml_text, message):
    path = _ros(tmp_path, yaml_text)
    with pytest.raises(MapError, match=message) as info:
        load_ros_map(path)
    assert "floor" in str(info.value)


def test_ros_empty_image_names_the_file(tmp_path):
    path = _ros(tmp_path)
    (tmp_path / "floor.pgm").write_bytes(b"")
    with pytest.raises(MapError, match=r"floor\.pgm is empty"):
        load_ros_map(path)
