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


# -- read_waypoints: every bad file is one TrajectoryError naming the file and the row ------------
@pytest.mark.parametrize(
    ("name", "body", "message"),
    [
        ("ragged.json", "[[0, 0, 1], [1, 2]]", r"row 1 must be \[x, y, z\] \(3 numbers, metres\)"),
        ("strings.json", '[[0, 0, 1], [1, "2", 3]]', r"row 1 must be \[x, y, z\].*\"2\""),
        ("nested.json", '{"waypoints_m": [[0, 0, 1], {"x": 1}]}', r"row 1 must be \[x, y, z\]"),
        ("deep.json", "[[0, 0, 1], [1, [2], 3]]", r"row 1 must be \[x, y, z\]"),
        ("nan.json", "[[0, 0, 1], [NaN, 1, 2]]", "row 1: x = nan is not a finite number"),
        ("inf.json", "[[0, 0, 1], [1, -Infinity, 2]]", "row 1: y = -inf is not a finite number"),
        ("one.json", "[[0, 0, 1]]", "at least 2 of them; got 1"),
        ("empty.json", "[]", "at least 2 of them; got 0"),
        ("far.json", "[[0, 0, 1], [1e12, 0, 1]]", r"row 1: x = 1e\+12 m is farther than 1e\+06 m"),
        ("huge.json", "[[0, 0, 1], [0, 0, 1" + "0" * 400 + "]]", "z is an integer too large"),
        ("record.json", '[{"label": "astar"}]', "record 0 .* has no 'waypoints_m' list"),
        ("object.json", '{"points": []}', "without a 'waypoints_m' or 'waypoints' list"),
        ("scalar.json", "3", "must be a list of rows of x,y,z metres, got int"),
        ("broken.json", "[[0, 0, 1],", "is not valid JSON: line 1, column 12"),
        (
            "ragged.csv",
            "x,y,z\n0,0,1\n1,2\n",
            "line 3: expected rows of x,y,z metres .*got 2 field",
        ),
        ("word.csv", "0,0,1\n1,abc,2\n", "line 2: field 2 'abc' is not a number"),
        ("nan.csv", "0,0,1\nnan,1,2\n", "line 2: x = nan is not a finite number"),
        ("far.csv", "0,0,1\n0,-2e6,1\n", r"line 2: y = -2e\+06 m is farther than"),
        ("one.csv", "x,y,z\n0,0,1\n", "at least 2 of them; got 1"),
    ],
)
def test_read_waypoints_bad_files(tmp_path, name, body, message):
    path = tmp_path / name
    path.write_text(body)
    with pytest.raises(TrajectoryError, match=message) as info:
        read_waypoints(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_read_waypoints_not_utf8_and_folder(tmp_path):
    path = tmp_path / "w.csv"
    path.write_bytes(b"0,0,1\n1,2,3 # caf\xe9\n")
    with pytest.raises(
        TrajectoryError, match=r"w\.csv is not UTF-8 text \(byte 0xe9 at offset 17\)"
    ):
        read_waypoints(path)
    with pytest.raises(TrajectoryError, match="is a folder, not a file"):
        read_waypoints(tmp_path)


def test_read_waypoints_csv_with_header_comments_and_blank_lines(tmp_path):
    path = tmp_path / "w.csv"
    path.write_text("# mission\nx, y, z\n0, 0, 1  # take-off\n\n3,4,2\n")
    np.testing.assert_allclose(read_waypoints(path), [[0, 0, 1], [3, 4, 2]])
    path = tmp_path / "w.json"
    path.write_text(json.dumps({"waypoints": [[0, 0, 1], [1e6, -1e6, 2]]}))
    np.testing.assert_allclose(read_waypoints(path), [[0, 0, 1], [1e6, -1e6, 2]])


def test_trajectory_command_with_bad_waypoints_prints_one_line(tmp_path, capsys):
    from uavnav.cli import main

    path = tmp_path / "w.json"
    path.write_text("[[0, 0, 1], [1e12, 0, 1]]")
    with pytest.raises(SystemExit) as info:
        main(["trajectory", str(path), "--out", str(tmp_path / "out")])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: waypoints file") and "MAX_COORDINATE_M" in err


def _duration(tmp_path, *args: str) -> float:
    waypoints = tmp_path / "w.csv"
    waypoints.write_text("0,0,1\n6,0,1\n")
    out = tmp_path / f"out{len(list(tmp_path.iterdir()))}"
    result = CliRunner().invoke(app, ["trajectory", str(waypoints), "--out", str(out), *args])
    assert result.exit_code == 0, result.output
    return json.loads(result.output)["duration_s"]


def test_trajectory_timing_comes_from_the_flight_config(tmp_path):
    """6 m at v_max 1 m/s and a_max 1 m/s² (FlightConfig's defaults): 1 s up, 5 s cruise (5 m),
    1 s down, 7 s; at v_max 2: 2 s up (2 m), 1 s cruise, 2 s down, 5 s."""
    from uavnav.flight.mission import FlightConfig

    assert (FlightConfig().v_max, FlightConfig().a_max) == (1.0, 1.0)
    assert _duration(tmp_path) == pytest.approx(7.0)
    assert _duration(tmp_path, "--set", "v_max=2") == pytest.approx(5.0)
    assert _duration(tmp_path, "--v-max", "2") == pytest.approx(5.0)
    assert _duration(tmp_path, "--set", "v_max=3", "--v-max", "2") == pytest.approx(5.0)


def test_trajectory_origin_comes_from_the_flight_config(tmp_path):
    from uavnav.flight.mission import FlightConfig

    waypoints = tmp_path / "w.csv"
    waypoints.write_text("0,0,1\n1,0,1\n")
    result = CliRunner().invoke(
        app, ["trajectory", str(waypoints), "--out", str(tmp_path / "o"), "--lat", "10"]
    )
    assert result.exit_code == 0, result.output
    plan = json.loads((tmp_path / "o" / "mission.plan").read_text())
    home = plan["mission"]["plannedHomePosition"]
    default = FlightConfig().export_origin
    assert home[0] == pytest.approx(10.0) and home[1] == pytest.approx(default.longitude_deg)


def test_trajectory_is_the_first_half_of_fly(tmp_path):
    """fly's pruned waypoints through `uavnav trajectory --map` give fly's polynomial: the same
    timing, yaw, clearance insertions and feasibility stretching (both happen here)."""
    from uavnav.config import load_config
    from uavnav.export.crazyswarm import write_crazyswarm_csv
    from uavnav.flight.mission import FlightConfig, plan_trajectory, smooth_waypoints
    from uavnav.maps import load_map
    from uavnav.plan.astar import astar

    grid = load_map("paper")
    overrides = ["v_max=4", "a_max=6", "yaw=velocity"]
    settings = load_config(FlightConfig, None, overrides)
    planned = plan_trajectory(grid, astar(grid).cells, settings)
    assert planned.insertions > 0 and planned.stretched.factor > 1.0  # both halves at work
    again = smooth_waypoints(planned.waypoints_m, settings, grid).trajectory
    for ours, fly in (
        (again.position, planned.trajectory.position),
        (again.yaw_spline, planned.trajectory.yaw_spline),
    ):
        np.testing.assert_array_equal(ours.coefficients, fly.coefficients)
        np.testing.assert_array_equal(ours.durations, fly.durations)

    waypoints = tmp_path / "w.json"
    waypoints.write_text(json.dumps({"waypoints_m": planned.waypoints_m.tolist()}))
    out = tmp_path / "out"
    args = ["trajectory", str(waypoints), "--map", "paper", "-o", str(out), "--yaw", "velocity"]
    result = CliRunner().invoke(app, [*args, "--set", "v_max=4", "--v-max", "4", "--a-max", "6"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert summary["clearance_insertions"] == planned.insertions
    assert summary["time_scale"] == pytest.approx(planned.stretched.factor)
    fly_file = write_crazyswarm_csv(
        tmp_path / "fly.csv", planned.trajectory.position, planned.trajectory.yaw_spline
    )
    assert (out / "crazyswarm.csv").read_text() == fly_file.read_text()
