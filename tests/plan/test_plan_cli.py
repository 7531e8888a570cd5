"""``uavnav plan`` on the paper preset."""

import itertools
import json
import sys

import numpy as np
import pytest
from plan_reference import bfs_steps, segment_is_clear
from typer.testing import CliRunner

from uavnav.cli import app, main
from uavnav.maps.presets import paper

runner = CliRunner()


def run_json(*args: str) -> dict:
    result = runner.invoke(app, ["plan", "paper", *args, "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.output)


def test_astar_json_on_paper():
    grid = paper()
    out = run_json("--planner", "astar")
    assert set(out) == {"steps", "length", "waypoints"}
    assert out["steps"] == bfs_steps(grid.occupancy, grid.start)[grid.goal] == 18
    assert out["length"] == pytest.approx(18.0)
    wp = out["waypoints"]
    assert wp[0] == [1, 1, 1] and wp[-1] == [8, 8, 5]
    for a, b in itertools.pairwise(wp):
        assert segment_is_clear(grid.occupancy, a, b)


def test_anyangle_json_on_paper_is_shorter_than_pruned_astar():
    grid = paper()
    astar_wp = np.array(run_json()["waypoints"])
    out = run_json("--planner", "anyangle")
    wp = np.array(out["waypoints"])
    assert out["steps"] == len(wp) - 1
    assert out["length"] == pytest.approx(np.linalg.norm(np.diff(wp, axis=0), axis=1).sum())
    assert out["length"] <= np.linalg.norm(np.diff(astar_wp, axis=0), axis=1).sum()
    for a, b in itertools.pairwise(wp):
        assert segment_is_clear(grid.occupancy, a, b)


def test_summary_without_json():
    result = runner.invoke(app, ["plan", "paper", "--planner", "anyangle", "--clearance", "1"])
    assert result.exit_code == 0, result.output
    assert "anyangle on paper" in result.output and "waypoints" in result.output


def test_bad_clearance_exits_with_status_2(monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["uavnav", "plan", "paper", "--clearance", "-1"])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2
    assert "clearance must be" in capsys.readouterr().err
