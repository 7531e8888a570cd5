"""``uavnav navigate --policy RUN --set sensor.kind=none``: a run trained without a sensor flies
the known map, and its path is the one its own evaluation (eval.json) took: two
implementations of the same greedy policy, one path."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tests.cli.test_errors import assert_usage_error, run_main
from tests.learn.tiny import MAX_STEPS, TINY_OVERRIDES


def _sets(*pairs: str) -> list[str]:
    return [arg for pair in pairs for arg in ("--set", pair)]


@pytest.mark.slow  # trains three runs
@pytest.mark.parametrize(
    ("variant", "extra"),
    [
        ("proposed", []),  # coords, the tie-break at δ 20
        ("proposed", ["observation.kind=patch"]),
        ("proposed-plus", ["learner.plan_iterations=24"]),  # the planner
    ],
    ids=["coords", "patch", "planner"],
)
def test_a_sensorless_run_flies_its_own_greedy_path_on_the_known_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], variant: str, extra: list[str]
) -> None:
    run = tmp_path / "run"
    train = ["train", "paper", "--variant", variant, "--episodes", "20", "--seeds", "1"]
    code, _, err = run_main(
        [*train, "--out", str(run), "--no-progress", *_sets(*TINY_OVERRIDES, *extra)], capsys
    )
    assert code == 0, err
    greedy = json.loads((run / "eval.json").read_text())["seeds"][0]

    out = tmp_path / "nav"
    known = _sets("sensor.kind=none", f"mdp.max_steps={MAX_STEPS}")
    code, _, err = run_main(
        ["navigate", "paper", "--policy", str(run), "--out", str(out), *known], capsys
    )
    assert code == 0, err
    episode = json.loads((out / "navigate.json").read_text())["episodes"][0]
    assert episode["path"] == greedy["path"]
    assert episode["steps"] == greedy["steps"] and episode["success"] == greedy["success"]
    ms = episode["decision_ms"]
    assert 0 < ms["mean"] <= ms["max"] and ms["first"] is not None

    # with the sensor on (navigate's default, a lidar) the same run is refused, before any work
    refused = tmp_path / "refused"
    code, stdout, err = run_main(
        ["navigate", "paper", "--policy", str(run), "--out", str(refused)], capsys
    )
    line = assert_usage_error(code, stdout, err)
    assert "trained without a sensor" in line and "--set sensor.kind=none" in line
    assert not refused.exists()
