"""``uavnav map check | show | convert`` through the typer app and the real entry point."""

from __future__ import annotations

import importlib.util
import json
import sys

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from uavnav.cli import app, main
from uavnav.maps import load_map
from uavnav.maps.grid import MOVES, GridMap

from .conftest import write_png

runner = CliRunner()


def _bfs_steps(grid: GridMap) -> int:
    """Fewest 6-connected moves from start to goal, by breadth-first search."""
    dist = {grid.start: 0}
    frontier = [grid.start]
    while frontier and grid.goal not in dist:
        nxt = []
        for cell in frontier:
            for move in MOVES:
                n = tuple(int(v) for v in np.add(cell, move))
                if n not in dist and grid.is_free(np.array(n)):
                    dist[n] = dist[cell] + 1
                    nxt.append(n)
        frontier = nxt
    return dist[grid.goal]


def test_check_prints_the_summary():
    result = runner.invoke(app, ["map", "check", "paper"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.stdout)
    assert info["shape"] == [10, 10, 10] and info["free_cells"] == 878
    assert info["reachable"] is True and "astar_steps" in info


@pytest.mark.skipif(
    importlib.util.find_spec("uavnav.plan") is None
    or importlib.util.find_spec("uavnav.plan.astar") is None,
    reason="uavnav.plan.astar (another engineer's module) is not there yet",
)
def test_check_reports_the_astar_steps():
    result = runner.invoke(app, ["map", "check", "paper"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["astar_steps"] == _bfs_steps(load_map("paper"))


def test_show_writes_a_png(tmp_path):
    out = tmp_path / "fig" / "paper.png"
    result = runner.invoke(app, ["map", "show", "paper", "--out", str(out)])
    assert result.exit_code == 0, result.output
    with Image.open(out) as im:
        assert im.format == "PNG" and min(im.size) > 300


def test_convert_an_image_with_cells_to_npz(tmp_path):
    src = write_png(tmp_path / "h.png", np.array([[0, 255], [0, 0]], dtype=np.uint8))
    out = tmp_path / "h.npz"
    args = ["map", "convert", str(src), "--out", str(out), "--start", "0,0,0", "--goal", "1,1,5"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    grid = GridMap.load(out)
    assert grid.start == (0, 0, 0) and grid.goal == (1, 1, 5)
    assert np.array_equal(grid.occupancy, load_map(src, (0, 0, 0), (1, 1, 5)).occupancy)
    assert json.loads(result.stdout)["reachable"] is True


@pytest.mark.parametrize(
    "argv",
    [
        ["map", "check", "nowhere.npz"],
        ["map", "check", "paper", "--start", "1,2"],
        ["map", "check", "paper", "--goal", "3,3,0"],  # inside an obstacle
        ["map", "convert", "paper", "--out", "paper.png"],
        ["map", "show", "paper", "--out", "paper.jpg"],
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, argv):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["uavnav", *argv])
    with pytest.raises(SystemExit) as info:
        main()
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err
    assert not list(tmp_path.iterdir())  # nothing written


def test_unreachable_goal_fails_check(tmp_path, monkeypatch, capsys):
    occ = np.zeros((3, 3, 1), dtype=bool)
    occ[1, :, 0] = True  # a wall across the grid
    GridMap(occ, (0, 0, 0), (2, 2, 0)).save(tmp_path / "wall.npz")
    monkeypatch.setattr(sys, "argv", ["uavnav", "map", "check", str(tmp_path / "wall.npz")])
    with pytest.raises(SystemExit) as info:
        main()
    assert info.value.code == 2 and "unreachable" in capsys.readouterr().err
