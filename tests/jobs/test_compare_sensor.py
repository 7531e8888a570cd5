"""`uavnav compare` with a sensor: the learners train on the belief (proposed-plus's planner
plans on it), and every learner and reference is flown through the sensor into
navigate/NAME.json, which the report tabulates."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from tests.cli.test_errors import assert_usage_error, run_main
from tests.report.test_belief_viewer import page_frames, point_count
from typer.testing import CliRunner

from uavnav.cli import app
from uavnav.maps.grid import GridMap
from uavnav.mdp.belief import BeliefConfig
from uavnav.mdp.belief_growth import read_belief
from uavnav.records.summary_file import read_summary

SENSE = ["--set", "sensor.kind=lidar", "--set", "observation.kind=belief_patch"]


def _tunnel(root: Path) -> Path:
    occ = np.ones((7, 3, 3), bool)
    occ[:, 1, 1] = False  # a straight tunnel, 7 cells long
    GridMap(occ, start=(0, 1, 1), goal=(6, 1, 1), name="tunnel").save(root / "tunnel.npz")
    return root / "tunnel.npz"


def test_an_observation_of_the_true_map_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["compare", str(_tunnel(tmp_path)), "--out", str(tmp_path / "r")]
    argv += ["--variants", "dqn", "--set", "sensor.kind=lidar"]
    line = assert_usage_error(*run_main(argv, capsys))
    assert "observation.kind=belief_patch" in line
    assert not (tmp_path / "r").exists()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("compare-sensor")
    out = root / "run"
    result = CliRunner().invoke(
        app,
        [
            "compare",
            str(_tunnel(root)),
            "--variants",
            "proposed,proposed-plus",
            "--seeds",
            "2",
            "--episodes",
            "20",
            "--out",
            str(out),
            "--no-progress",
            *SENSE,
            "--set",
            "sensor.dropout=0.05",
            "--set",
            "mdp.max_steps=20",
            "--set",
            "learner.learning_starts=32",
        ],
    )
    assert result.exit_code == 0, result.output
    return out


@pytest.mark.slow
def test_every_row_is_flown_through_the_sensor(run_dir: Path) -> None:
    rows = {p.stem: json.loads(p.read_text()) for p in (run_dir / "navigate").glob("*.json")}
    assert set(rows) == {
        "proposed",
        "proposed-plus",
        "dstar-lite",
        "replan-astar",
        "mdp-planning",
        "rule",
        "oracle",
    }
    for name, row in rows.items():
        assert row["learned"] == (name in ("proposed", "proposed-plus"))
        assert [e["seed"] for e in row["episodes"]] == [0, 1]
        assert row["sensor"]["kind"] == "lidar" and row["sensor"]["dropout"] == 0.05
    # a straight tunnel: everything that does not learn flies it in the oracle's 6 steps
    for name in ("dstar-lite", "replan-astar", "mdp-planning", "rule", "oracle"):
        for e in rows[name]["episodes"]:
            assert e["success"] and e["steps"] == 6 and e["collisions"] == 0, (name, e)


@pytest.mark.slow
def test_a_learner_row_is_its_eval_json_episode(run_dir: Path) -> None:
    """Two implementations of the same episode: eval.json's compiled roll-out and the navigate
    loop of navigate/NAME.json fly each seed's network with the same noise, move for move."""
    for variant in ("proposed", "proposed-plus"):  # the MLP and the planner on the belief
        evaluation = json.loads((run_dir / "train" / variant / "eval.json").read_text())
        row = json.loads((run_dir / "navigate" / f"{variant}.json").read_text())
        for seed, episode in zip(evaluation["seeds"], row["episodes"], strict=True):
            assert seed["seed"] == episode["seed"]
            assert seed["path"] == episode["path"], variant
            assert seed["outcome"] == episode["outcome"]


@pytest.mark.slow
def test_the_report_tabulates_the_rows(run_dir: Path) -> None:
    unknown = read_summary(run_dir / "summary.json").unknown_map
    assert list(unknown) == [
        "proposed",
        "proposed-plus",
        "dstar-lite",
        "replan-astar",
        "mdp-planning",
        "rule",
        "oracle",
    ]
    for name, r in unknown.items():
        row = json.loads((run_dir / "navigate" / f"{name}.json").read_text())
        success = [float(e["success"]) for e in row["episodes"]]
        assert r.success.values == tuple(success)
        assert r.success.mean.value == pytest.approx(np.mean(success))
    assert unknown["oracle"].steps_over_oracle.mean.value == 1.0
    report = (run_dir / "report.md").read_text()
    assert "## On the map never seen: through the sensor" in report
    assert "| oracle | 2 | 100 [100, 100] | 1.000 [1.000, 1.000] |" in report


@pytest.mark.slow
def test_the_belief_viewer_plays_each_rows_first_seed(run_dir: Path) -> None:
    """viewer_unknown.html, linked from the report: the learners, then D* Lite and the oracle
    (then the other references), each its first seed's episode, a frame a step."""
    order = ["proposed", "proposed-plus", "dstar-lite", "oracle", "replan-astar"]
    order += ["mdp-planning", "rule"]
    page = (run_dir / "viewer_unknown.html").read_text()
    scenes = page_frames(page)
    assert len(scenes) == len(order)
    at = [page.index(f"{name}, seed 0") for name in order]
    assert at == sorted(at)
    for name, frames in zip(order, scenes, strict=True):
        row = json.loads((run_dir / "navigate" / f"{name}.json").read_text())
        record = read_belief(run_dir / "navigate" / f"{name}_belief_seed0.npz")
        assert len(frames) == row["episodes"][0]["steps"] + 1 == record.growth.last_step + 1
        final = record.final_states(BeliefConfig(**row["belief"]))
        assert point_count(frames[-1]["data"][0]) == int((final == 2).sum())
    assert not list((run_dir / "navigate").glob("*_belief_seed1.npz"))  # the first seed only
    assert "[viewer_unknown.html](viewer_unknown.html)" in (run_dir / "report.md").read_text()
