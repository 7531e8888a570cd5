"""``uavnav trajectory`` smoke run: the four exports appear and agree with the waypoints."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from uavnav.cli import app
from uavnav.cli.trajectory import read_waypoints
from uavnav.errors import TrajectoryError


def test_trajectory_command_writes_all_exports(tmp_path):
    waypoints = tmp_path / "w.csv"
    waypoints.write_text("x,y,z\n0,0,1\n3,0,1.5\n3,4,2\n")
    result = CliRunner().invoke(
        app, ["trajectory", str(waypoints), "--out", str(tmp_path / "out"), "--rate", "20"]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert summary["segments"] == 2
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert names == ["crazyswarm.csv", "mission.plan", "mission.waypoints", "trajectory.csv"]
    table = np.loadtxt(tmp_path / "out" / "trajectory.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[0, 1:4], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(table[-1, 1:4], [3, 4, 2], atol=1e-12)
    assert table[-1, 0] == pytest.approx(summary["duration_s"], abs=1e-6)


def test_read_waypoints_formats_and_errors(tmp_path):
    flight = tmp_path / "flight.json"
    flight.write_text(json.dumps([{"label": "astar", "waypoints_m": [[0, 0, 1], [1, 2, 3]]}]))
    np.testing.assert_allclose(read_waypoints(flight), [[0, 0, 1], [1, 2, 3]])
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2\n3,4\n")
    with pytest.raises(TrajectoryError, match="rows of x,y,z"):
        read_waypoints(bad)
    with pytest.raises(TrajectoryError, match="does not exist"):
        read_waypoints(tmp_path / "missing.csv")
