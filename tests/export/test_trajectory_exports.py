"""Every export is parsed back and compared with the trajectory it came from."""

from __future__ import annotations

import csv
import json

import numpy as np
import pymap3d
import pytest

from uavnav.errors import ExportError
from uavnav.export.crazyswarm import (
    HEADER,
    crazyswarm_rows,
    read_crazyswarm_csv,
    write_crazyswarm_csv,
)
from uavnav.export.csv import COLUMNS, write_trajectory_csv
from uavnav.export.qgc import plan_dict, to_geodetic, write_qgc_plan, write_qgc_wpl
from uavnav.maps.geo_origin import GeoOrigin
from uavnav.trajectory.min_derivative import minimum_derivative
from uavnav.trajectory.min_snap import MinSnapTrajectory

WAYPOINTS = np.array([[0, 0, 1], [4, 0, 1.5], [4, 3, 2], [0, 5, 1.2]], dtype=float)


@pytest.fixture
def traj() -> MinSnapTrajectory:
    return MinSnapTrajectory.through(WAYPOINTS, [2.0, 1.5, 2.25], yaw="velocity")


def test_sampled_csv_round_trip(traj, tmp_path):
    path = write_trajectory_csv(traj, tmp_path / "traj.csv", rate_hz=10.0)
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    assert tuple(rows[0]) == COLUMNS
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (58 + 1, 14)  # t = 0, 0.1, …, 5.7 (58 rows) and the end 5.75
    np.testing.assert_allclose(data[:58, 0], np.arange(58) / 10.0, atol=1e-12)
    assert data[-1, 0] == pytest.approx(5.75)
    f = traj.flat(data[:, 0])
    expected = np.column_stack([f.position, f.velocity, f.acceleration, f.jerk, f.yaw])
    np.testing.assert_allclose(data[:, 1:], expected, rtol=1e-9, atol=1e-9)
    assert [p.name for p in tmp_path.iterdir()] == ["traj.csv"]  # no temporary file left
    with pytest.raises(ExportError, match="rate_hz"):
        write_trajectory_csv(traj, tmp_path / "bad.csv", rate_hz=0.0)


def horner_like_uav_trajectory(rows: np.ndarray, t: float) -> np.ndarray:
    """Crazyswarm's evaluation: walk the rows to the segment, Horner on each axis."""
    start = 0.0
    for row in rows:
        if t <= start + row[0]:
            tau = t - start
            return np.array(
                [
                    np.polynomial.polynomial.polyval(tau, row[1 + 8 * a : 9 + 8 * a])
                    for a in range(4)
                ]
            )
        start += row[0]
    raise AssertionError("t past the end")


def test_crazyswarm_csv_evaluates_to_the_trajectory(traj, tmp_path):
    path = write_crazyswarm_csv(tmp_path / "cf.csv", traj.position, traj.yaw_spline)
    lines = path.read_text().splitlines()
    assert lines[0] == HEADER
    assert lines[0].split(",")[:3] == ["duration", "x^0", "x^1"]
    assert lines[0].split(",")[-1] == "yaw^7" and len(lines[0].split(",")) == 33
    rows = np.loadtxt(path, delimiter=",", skiprows=1, usecols=range(33), ndmin=2)
    assert rows.shape == (3, 33)
    np.testing.assert_allclose(rows[:, 0], [2.0, 1.5, 2.25])
    np.testing.assert_allclose(rows[:, 25 + 4 :], 0.0)  # cubic yaw zero-padded to 8 coefficients
    for t in np.linspace(0, traj.duration, 37):
        f = traj.flat(t)
        got = horner_like_uav_trajectory(rows, t)
        np.testing.assert_allclose(got[:3], f.position, rtol=1e-12, atol=1e-12)
        assert got[3] == pytest.approx(float(f.yaw), abs=1e-12)
    position, yaw = read_crazyswarm_csv(path)
    np.testing.assert_array_equal(position.coefficients, traj.position.coefficients)
    np.testing.assert_array_equal(yaw.coefficients[:, :4], traj.yaw_spline.coefficients)


def test_crazyswarm_refuses_high_degree_and_mismatched_yaw(traj):
    crackle = minimum_derivative(WAYPOINTS, [2.0, 1.5, 2.25], order=5)  # degree 9
    with pytest.raises(ExportError, match="degree 9"):
        crazyswarm_rows(crackle)
    other_yaw = MinSnapTrajectory.through(WAYPOINTS, [1.0, 1.0, 1.0]).yaw_spline
    with pytest.raises(ExportError, match="durations that differ"):
        crazyswarm_rows(traj.position, other_yaw)
    with pytest.raises(ExportError, match="yaw polynomial of dim 1, got dim 3"):
        crazyswarm_rows(traj.position, traj.position)
    with pytest.raises(ExportError, match="position polynomial of dim 3, got dim 1"):
        crazyswarm_rows(traj.yaw_spline)
    rows = crazyswarm_rows(traj.position)
    np.testing.assert_array_equal(rows[:, 25:], 0.0)  # no yaw given: zero yaw


ORIGIN = GeoOrigin(latitude_deg=-33.8688, longitude_deg=151.2093, altitude_m=58.0)


def test_wpl_round_trips_to_enu(tmp_path):
    path = write_qgc_wpl(tmp_path / "mission.waypoints", WAYPOINTS, ORIGIN, takeoff=True)
    lines = path.read_text().splitlines()
    assert lines[0] == "QGC WPL 110"
    fields = [line.split("\t") for line in lines[1:]]
    assert all(len(f) == 12 for f in fields)
    home = fields[0]
    assert home[:4] == ["0", "1", "0", "16"]
    assert [float(v) for v in home[8:11]] == [-33.8688, 151.2093, 58.0]
    items = fields[1:]
    assert [int(f[0]) for f in items] == [1, 2, 3, 4]
    assert [int(f[3]) for f in items] == [22, 16, 16, 16]
    assert all(f[1] == "0" and f[2] == "3" and f[11] == "1" for f in items)
    lat, lon, rel = (np.array([float(f[i]) for f in items]) for i in (8, 9, 10))
    e, n, u = pymap3d.geodetic2enu(lat, lon, rel + 58.0, -33.8688, 151.2093, 58.0)
    np.testing.assert_allclose(np.column_stack([e, n, u]), WAYPOINTS, atol=1e-6)
    # The axis convention: +y is north (latitude grows), +x is east (longitude grows).
    assert lat[2] > lat[1] and lon[1] > lon[0]
    no_takeoff = write_qgc_wpl(tmp_path / "b.waypoints", WAYPOINTS, ORIGIN, takeoff=False)
    assert {line.split("\t")[3] for line in no_takeoff.read_text().splitlines()[2:]} == {"16"}


def test_plan_is_valid_json_with_the_right_items(tmp_path):
    path = write_qgc_plan(tmp_path / "mission.plan", WAYPOINTS, ORIGIN, cruise_speed=3.0)
    doc = json.loads(path.read_text())
    assert doc["fileType"] == "Plan" and doc["version"] == 1
    assert doc["groundStation"] == "QGroundControl"
    mission = doc["mission"]
    assert mission["plannedHomePosition"] == [-33.8688, 151.2093, 58.0]
    assert mission["cruiseSpeed"] == 3.0
    items = mission["items"]
    assert [i["command"] for i in items] == [22, 16, 16, 16]
    assert [i["doJumpId"] for i in items] == [1, 2, 3, 4]
    assert all(i["type"] == "SimpleItem" and i["frame"] == 3 for i in items)
    assert all(i["AMSLAltAboveTerrain"] is None and i["autoContinue"] is True for i in items)
    params = np.array([i["params"][4:] for i in items])
    assert [i["Altitude"] for i in items] == list(params[:, 2])
    e, n, u = pymap3d.geodetic2enu(
        params[:, 0], params[:, 1], params[:, 2] + 58.0, -33.8688, 151.2093, 58.0
    )
    np.testing.assert_allclose(np.column_stack([e, n, u]), WAYPOINTS, atol=1e-6)
    assert plan_dict(WAYPOINTS, ORIGIN) == json.loads(
        write_qgc_plan(tmp_path / "again.plan", WAYPOINTS, ORIGIN).read_text()
    )


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"latitude_deg": 90.5}, "latitude_deg must be in"),
        ({"latitude_deg": -91.0}, "latitude_deg must be in"),
        ({"longitude_deg": 181.0}, "longitude_deg must be in"),
        ({"longitude_deg": float("nan")}, "longitude_deg must be finite"),
        ({"altitude_m": float("inf")}, "altitude_m must be finite"),
        ({"latitude_deg": "north"}, "latitude_deg must be a number"),
    ],
)
def test_bad_origin_is_an_export_error(kwargs, message):
    with pytest.raises(ExportError, match=message):
        GeoOrigin(**kwargs)


def test_bad_waypoints_are_an_export_error():
    with pytest.raises(ExportError, match=r"waypoints\[1\]"):
        to_geodetic(np.array([[0, 0, 0], [np.nan, 0, 0]]), ORIGIN)
    with pytest.raises(ExportError, match=r"\(N ≥ 1, 3\)"):
        to_geodetic(np.zeros((2, 2)), ORIGIN)


def test_crazyswarm_refuses_more_pieces_than_the_firmware_holds_and_splits_them(tmp_path):
    from uavnav.export.crazyswarm import MAX_PIECES, write_crazyswarm_parts

    assert MAX_PIECES == 4096 // (4 * 8 * 4 + 4)  # 31 poly4d pieces of 132 bytes in 4 KiB
    rng = np.random.default_rng(0)
    points = np.cumsum(rng.uniform(0.5, 1.0, size=(41, 3)), axis=0)
    long = MinSnapTrajectory.through(points, np.ones(40))
    with pytest.raises(ExportError, match=r"40 pieces.*at most 31"):
        write_crazyswarm_csv(tmp_path / "cf.csv", long.position, long.yaw_spline)
    assert not (tmp_path / "cf.csv").exists()
    paths = write_crazyswarm_parts(tmp_path / "cf.csv", long.position, long.yaw_spline)
    assert [p.name for p in paths] == ["cf_part1.csv", "cf_part2.csv"]
    parts = [read_crazyswarm_csv(p)[0] for p in paths]
    assert [p.n_segments for p in parts] == [31, 9]
    np.testing.assert_allclose(parts[1].evaluate(np.array([0.0]))[0], points[31], atol=1e-9)
    np.testing.assert_allclose(parts[1].evaluate(np.array([9.0]))[0], points[40], atol=1e-9)
    short = MinSnapTrajectory.through(points[:6], np.ones(5))
    written = write_crazyswarm_parts(tmp_path / "short.csv", short.position)
    assert [p.name for p in written] == ["short.csv"]
