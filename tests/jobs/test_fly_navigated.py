"""``uavnav fly --path NAVIGATOR``: the path a navigator takes through a map it has never seen,
flown; the same episodes as ``uavnav navigate`` with the same settings, and the sensor settings
refused where no navigator uses them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tests.cli.test_errors import assert_usage_error, run_main

from uavnav.maps import load_map
from uavnav.plan.astar import astar

NOISE = ["--set", "sensor.range_noise=0.02", "--set", "sensor.dropout=0.05"]


def _run(argv: list[str]) -> None:
    from uavnav.cli import main

    with pytest.raises(SystemExit) as done:
        main(argv)
    assert done.value.code in (0, None)


def test_fly_flies_the_episodes_navigate_takes(tmp_path: Path) -> None:
    _run(
        [
            "fly",
            "detour",
            "--path",
            "dstar-lite",
            "--seeds",
            "2",
            "--out",
            str(tmp_path / "f"),
            *NOISE,
        ]
    )
    _run(["navigate", "detour", "--seeds", "2", "--out", str(tmp_path / "n"), *NOISE])
    flown = json.loads((tmp_path / "f" / "navigate.json").read_text())
    navigated = json.loads((tmp_path / "n" / "navigate.json").read_text())
    assert [e["path"] for e in flown["episodes"]] == [e["path"] for e in navigated["episodes"]]
    assert flown["navigate"]["sensor"]["range_noise"] == 0.02
    flights = json.loads((tmp_path / "f" / "flight.json").read_text())
    arrived = [e["seed"] for e in flown["episodes"] if e["success"]]
    assert arrived and [f["seed"] for f in flights] == arrived
    paths = {e["seed"]: {tuple(c) for c in e["path"]} for e in flown["episodes"]}
    for f in flights:  # flown in the cells the drone passed through, judged on the true map too
        assert {tuple(c) for c in f["waypoints_cells"]} <= paths[f["seed"]]
        assert f["true_map"]["collision"] is False
        assert f["true_map"]["min_clearance_m"] >= f["min_clearance_m"]
    manifest = json.loads((tmp_path / "f" / "manifest.json").read_text())
    assert manifest["navigate"]["sensor"]["kind"] == "lidar"


def test_without_a_sensor_the_navigator_flies_the_optimum(tmp_path: Path) -> None:
    _run(
        [
            "fly",
            "detour",
            "--path",
            "dstar-lite",
            "--set",
            "sensor.kind=none",
            "--out",
            str(tmp_path / "f"),
        ]
    )
    flown = json.loads((tmp_path / "f" / "navigate.json").read_text())
    assert flown["episodes"][0]["steps"] == astar(load_map("detour")).steps


@pytest.mark.parametrize(
    "extra", [["--set", "sensor.kind=lidar"], ["--seeds", "2"], ["--set", "mdp.max_steps=9"]]
)
def test_sensor_settings_need_a_navigator(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str]
) -> None:
    argv = ["fly", "detour", "--path", "astar", "--out", str(tmp_path / "f"), *extra]
    line = assert_usage_error(*run_main(argv, capsys))
    assert "navigated through a sensor" in line
    assert not (tmp_path / "f").exists()


def test_a_navigator_that_never_arrives_is_refused_before_the_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["fly", "detour", "--path", "rule", "--out", str(tmp_path / "f")]
    line = assert_usage_error(*run_main(argv, capsys))
    assert "no episode reached the goal" in line
    assert not (tmp_path / "f").exists()
