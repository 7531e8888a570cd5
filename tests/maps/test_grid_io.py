"""The map record: .npz round trip and every malformed input it must refuse."""

from __future__ import annotations

import numpy as np
import pytest

from uavnav.errors import MapError
from uavnav.maps.checks import MAX_CELLS, check_size
from uavnav.maps.grid import GridMap


def _open_grid(shape=(4, 5, 3)) -> np.ndarray:
    return np.zeros(shape, dtype=bool)


def test_npz_round_trip_keeps_rectangular_cells_and_origin(tmp_path):
    occ = _open_grid()
    occ[2, 1:4, 0:2] = True
    grid = GridMap(occ, (0, 0, 0), (3, 4, 2), cell_size=(0.5, 2.0, 0.25), origin=(10, -3, 1.5))
    path = grid.save(tmp_path / "m.npz")
    back = GridMap.load(path)
    assert np.array_equal(back.occupancy, occ)
    assert back.start == (0, 0, 0) and back.goal == (3, 4, 2)
    assert back.cell_size == (0.5, 2.0, 0.25)
    assert back.origin == (10.0, -3.0, 1.5)
    # centre of cell (3, 4, 2): origin + (index + 0.5) * cell size
    assert np.allclose(back.to_metric((3, 4, 2)), (10 + 1.75, -3 + 9.0, 1.5 + 0.625))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"start": (4, 0, 0)}, "start (4, 0, 0) is outside"),
        ({"goal": (0, 0, -1)}, "goal (0, 0, -1) is outside"),
        ({"start": (2, 2, 0)}, "start (2, 2, 0) is inside an obstacle"),
        ({"goal": (2, 2, 0)}, "goal (2, 2, 0) is inside an obstacle"),
        ({"cell_size": 0.0}, "cell_size must be positive"),
        ({"cell_size": (1.0, -1.0, 1.0)}, "cell_size must be positive"),
        ({"cell_size": float("nan")}, "cell_size must be positive and finite"),
        ({"cell_size": (1.0, float("inf"), 1.0)}, "cell_size must be positive and finite"),
        ({"origin": (0.0, float("nan"), 0.0)}, "origin must be 3 finite"),
    ],
)
def test_bad_fields_are_refused_by_name(kwargs, message):
    occ = _open_grid()
    occ[2, 2, 0] = True
    fields = {"occupancy": occ, "start": (0, 0, 0), "goal": (3, 4, 2), **kwargs}
    with pytest.raises(MapError, match=message.replace("(", r"\(").replace(")", r"\)")):
        GridMap(**fields)


def test_occupancy_must_be_3d_and_boolean():
    with pytest.raises(MapError, match="3D array"):
        GridMap(np.zeros((4, 4), dtype=bool), (0, 0, 0), (1, 1, 0))
    with pytest.raises(MapError, match="boolean"):
        GridMap(np.zeros((4, 4, 4), dtype=np.uint8), (0, 0, 0), (1, 1, 1))


def test_npz_missing_and_unknown_keys_name_the_key(tmp_path):
    occ = _open_grid()
    np.savez(tmp_path / "missing.npz", occupancy=occ, start=np.array([0, 0, 0]))
    with pytest.raises(MapError, match=r"lacks key\(s\) \['goal'\]"):
        GridMap.load(tmp_path / "missing.npz")
    np.savez(tmp_path / "extra.npz", occupancy=occ, start=[0, 0, 0], goal=[1, 1, 1], colour=[1, 2])
    with pytest.raises(MapError, match=r"unknown key\(s\) \['colour'\]"):
        GridMap.load(tmp_path / "extra.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(MapError, match=r"not a readable \.npz"):
        GridMap.load(tmp_path / "junk.npz")


def test_npz_bad_content_names_the_file(tmp_path):
    occ = _open_grid()
    occ[1, 1, 1] = True
    np.savez(tmp_path / "blocked.npz", occupancy=occ, start=[1, 1, 1], goal=[0, 0, 0])
    with pytest.raises(MapError, match=r"blocked.npz: start \(1, 1, 1\) is inside an obstacle"):
        GridMap.load(tmp_path / "blocked.npz")


def test_too_large_grid_is_refused_before_allocation():
    side = round(MAX_CELLS ** (1 / 3)) + 2
    with pytest.raises(MapError, match="downsample"):
        check_size((side, side, side))
    check_size((side - 4, side - 4, side - 4))  # just under the limit passes
