"""``uavnav navigate``: the run folder's files, the navigators that do not learn on a map with a
dead end, and the bad input refused before any work (one error line, exit 2, nothing written)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from tests.cli.test_errors import assert_usage_error, run_main
from tests.report.test_belief_viewer import page_frames, point_count

from uavnav.config.convert import to_dict
from uavnav.learn.config import train_config
from uavnav.maps.grid import GridMap
from uavnav.mdp.belief import BeliefConfig
from uavnav.mdp.belief_growth import read_belief
from uavnav.plan.navigators import RuleNavigator, View
from uavnav.plan.replan import replan_astar

NOISE = ["--set", "sensor.range_noise=0.02", "--set", "sensor.dropout=0.05"]


@pytest.fixture(scope="module")
def dstar_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("nav") / "dstar"
    with pytest.raises(SystemExit) as done:
        from uavnav.cli import main

        main(["navigate", "detour", "--out", str(out), "--seeds", "2", "--scans", *NOISE])
    assert done.value.code in (0, None)
    return out


def test_navigate_json_has_the_promised_fields(dstar_run: Path) -> None:
    data = json.loads((dstar_run / "navigate.json").read_text())
    assert data["sensor"]["kind"] == "lidar" and data["sensor"]["range_max_m"] == 5.0
    assert data["sensor"]["range_noise"] == 0.02 and data["sensor"]["beams"] == 120
    assert data["belief"] == {
        "prob_hit": 0.7,
        "prob_miss": 0.4,
        "clamp_min": 0.1192,
        "clamp_max": 0.971,
        "occupied_above": 0.5,
    }
    assert [e["seed"] for e in data["episodes"]] == [0, 1]
    for e in data["episodes"]:
        assert {"success", "steps", "oracle_steps", "collisions", "replans", "decision_ms"} <= set(
            e
        )
        assert e["oracle_steps"] == 19  # A* on the true detour map
        path = np.asarray(e["path"])
        assert np.all(np.abs(np.diff(path, axis=0)).sum(axis=1) <= 1)  # one face move a step
        assert len(path) == e["steps"] + 1
        if e["success"]:
            # a map it has never seen costs the free-space planner detours, never fewer steps
            assert e["steps"] >= e["oracle_steps"] and e["collisions"] == 0
            assert list(path[-1]) == data["map"]["goal"]
        assert e["decision_ms"]["mean"] <= e["decision_ms"]["max"]


def test_the_belief_file_and_the_scans(dstar_run: Path) -> None:
    data = json.loads((dstar_run / "navigate.json").read_text())
    with np.load(dstar_run / "belief_seed0.npz") as belief:
        assert belief["shape"].tolist() == data["map"]["shape"]
        assert belief["known"].dtype == bool and belief["known"].shape == tuple(belief["shape"])
        assert belief["known"].any() and not belief["known"].all()
        assert np.all(belief["log_odds"][~belief["known"]] == 0)
    steps = data["episodes"][0]["steps"]
    scans = sorted((dstar_run / "scans" / "seed0").glob("*.pcd"))
    assert [p.name for p in scans[:2]] == ["00000.pcd", "00001.pcd"]
    assert len(scans) == steps + 1  # the first scan, then one after every move
    lines = scans[1].read_text().splitlines()
    header = dict(line.split(" ", 1) for line in lines[1:11])
    assert header["FIELDS"] == "x y z" and header["WIDTH"] == "24" and header["HEIGHT"] == "5"
    tx, ty, tz, qw, qx, qy, qz = (float(v) for v in header["VIEWPOINT"].split())
    assert math.isclose(qw * qw + qz * qz, 1.0, abs_tol=1e-6) and qx == qy == 0
    # the drone moved one cell: the viewpoint is that cell's centre (no drift set)
    cell = data["episodes"][0]["path"][1]
    assert [tx, ty, tz] == pytest.approx([c + 0.5 for c in cell])
    points = np.array([[float(v) for v in line.split()] for line in lines[11:]])
    assert points.shape == (120, 3)
    finite = np.isfinite(points).all(axis=1)
    reach = np.linalg.norm(points[finite] - [tx, ty, tz], axis=1)
    assert np.all(reach <= 5.0 + 1e-4)  # no return: exactly range_max along the beam
    assert np.isclose(reach, 5.0, atol=1e-4).any()


def test_the_recorded_growth_replays_to_the_final_belief(dstar_run: Path) -> None:
    """The change list of each D* Lite episode, replayed, gives the final belief's known and
    occupied cells exactly (the belief the file also holds whole)."""
    data = json.loads((dstar_run / "navigate.json").read_text())
    cfg = BeliefConfig(**data["belief"])
    for e in data["episodes"]:
        record = read_belief(dstar_run / f"belief_seed{e['seed']}.npz")
        growth = record.growth
        assert growth is not None and growth.last_step == e["steps"]
        assert np.all(np.diff(growth.step) >= 0) and growth.step.max() <= e["steps"]
        *_, last = growth.replay(record.known.size)
        final = record.final_states(cfg)
        assert np.array_equal(last, final)
        assert np.array_equal(last != 0, record.known.reshape(-1))
        assert (final == 2).any() and (final == 1).any()


def test_the_viewer_plays_every_step(dstar_run: Path) -> None:
    """viewer.html: a scene a seed, a frame a step (step 0 the first scan), the last frame's
    believed-occupied cells the final belief's."""
    data = json.loads((dstar_run / "navigate.json").read_text())
    page = (dstar_run / "viewer.html").read_text()
    scenes = page_frames(page)
    assert len(scenes) == len(data["episodes"]) == 2
    assert page.count("plotly.js v") == 1  # inlined once, for every scene
    for e, frames in zip(data["episodes"], scenes, strict=True):
        assert [f["name"] for f in frames] == [str(t) for t in range(e["steps"] + 1)]
        final = read_belief(dstar_run / f"belief_seed{e['seed']}.npz").final_states(
            BeliefConfig(**data["belief"])
        )
        occupied, free, path, drone = frames[-1]["data"]
        assert occupied["name"].startswith("believed occupied")
        assert point_count(occupied) == int((final == 2).sum())
        assert point_count(free) == int((final == 1).sum())
        assert point_count(path) == e["steps"] + 1 and point_count(drone) == 1


def test_every_reference_runs_and_the_oracle_is_the_lower_bound(tmp_path: Path, capsys) -> None:
    rows = {}
    for policy in ("replan-astar", "mdp-planning", "rule", "oracle"):
        code, _, err = run_main(
            ["navigate", "detour", "--policy", policy, "--out", str(tmp_path / policy), *NOISE],
            capsys,
        )
        assert code == 0, err
        rows[policy] = json.loads((tmp_path / policy / "navigate.json").read_text())
    oracle = rows["oracle"]["episodes"][0]
    assert oracle["success"] and oracle["steps"] == oracle["oracle_steps"] == 19
    assert not rows["rule"]["episodes"][0]["success"]  # the cup traps the greedy rule
    replanned = rows["replan-astar"]["episodes"][0]
    assert replanned["success"] and replanned["steps"] > 19 and replanned["replans"] > 0
    planned = rows["mdp-planning"]["episodes"][0]  # value iteration on the belief, out of the cup
    assert planned["success"] and planned["steps"] > 19 and planned["collisions"] == 0


def test_the_rule_never_steps_into_a_believed_obstacle() -> None:
    blocked = np.zeros((3, 3, 3), bool)
    blocked[2, 1, 1] = True
    rule = RuleNavigator()
    rule.reset((3, 3, 3), (2, 1, 1))
    view = View(blocked, blocked | True, (1, 1, 1), (2, 1, 1))
    action = rule.decide(view).action
    assert action != 0 and action >= 0  # +row enters the believed obstacle


def test_replanned_astar_takes_unknown_cells_as_free() -> None:
    blocked = np.zeros((5, 1, 1), bool)
    plan = replan_astar(blocked, (0, 0, 0), (4, 0, 0))
    assert plan.cost == 4


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--set", "sensor.range_max_m=0"], "sensor.range_max_m must be > 0"),
        (["--set", "sensor.range_min_m=3", "--set", "sensor.range_max_m=2"], "range_min_m"),
        (["--set", "sensor.h_angle_min=-4", "--set", "sensor.h_angle_max=4"], "over 360°"),
        (["--set", "sensor.h_angle_increment=0"], "zero beams"),
        (["--set", "sensor.range_noise=-0.1"], "sensor.range_noise must be ≥ 0"),
        (["--set", "sensor.h_angle_increment=0.0001"], "fit in memory"),
        (["--set", "sensor.h_angle_increment=0.001", "--set", "sensor.range_max_m=2000"], "GiB"),
        (["--policy", "nowhere"], "neither a navigator"),
    ],
)
def test_bad_input_is_refused_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], says: str
) -> None:
    out = tmp_path / "out"
    code, stdout, err = run_main(["navigate", "detour", "--out", str(out), *args], capsys)
    line = assert_usage_error(code, stdout, err)
    assert says in line
    assert not out.exists()


def test_a_run_trained_without_a_sensor_and_an_unreachable_goal_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trained = tmp_path / "trained"
    trained.mkdir()
    (trained / "manifest.json").write_text(json.dumps({"kind": "train"}))
    (trained / "config.yaml").write_text(yaml.safe_dump(to_dict(train_config("proposed"))))
    out = tmp_path / "out"
    code, stdout, err = run_main(
        ["navigate", "detour", "--policy", str(trained), "--out", str(out)], capsys
    )
    assert "trained without a sensor" in assert_usage_error(code, stdout, err)
    occ = np.zeros((5, 5, 3), bool)
    occ[2] = True
    walled = tmp_path / "walled.npz"
    GridMap(occ, start=(0, 0, 0), goal=(4, 4, 2)).save(walled)
    code, stdout, err = run_main(["navigate", str(walled), "--out", str(out)], capsys)
    assert "unreachable" in assert_usage_error(code, stdout, err)
    assert not out.exists()
