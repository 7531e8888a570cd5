"""A generalist trained with a lidar, evaluated on held-out maps it never saw nor was given: its
rows and the navigators that do not learn carry navigate's fields, on the same maps and noise."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tests.cli.test_errors import run_main

SENSED = [
    "--set", "train.variant=proposed", "--set", "train.learner.network=mlp",
    "--set", "train.sensor.kind=lidar", "--set", "train.sensor.range_noise=0.02",
    "--set", "train.observation.kind=belief_patch", "--set", "maps.shape=[10,10,5]",
    "--set", "train_maps=4", "--set", "train.mdp.max_steps=40",
]  # fmt: skip


@pytest.mark.slow
def test_a_sensed_generalist_is_evaluated_beside_the_references(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "gen"
    code, _, err = run_main(
        ["train-generalist", "--out", str(run), "--episodes", "30", "--seeds", "2",
         "--no-progress", *SENSED],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    out = tmp_path / "eval.json"
    code, _, err = run_main(["evaluate", str(run), "--count", "3", "--out", str(out)], capsys)
    assert code == 0, err
    data = json.loads(out.read_text())
    assert data["sensor"]["kind"] == "lidar" and data["belief"]["prob_hit"] == 0.7
    labels = [p["label"] for p in data["policies"]]
    assert labels == [
        "proposed (seed 0)", "proposed (seed 1)", "dstar-lite", "replan-astar", "mdp-planning",
        "rule", "oracle",
    ]  # fmt: skip
    for row in data["policies"]:
        assert len(row["episodes"]) == 3
        for e in row["episodes"]:
            assert {"success", "steps", "oracle_steps", "collisions", "replans"} <= set(e)
            assert e["oracle_steps"] == e["astar_steps"]
            assert e["decision_ms"]["mean"] is not None
    oracle = data["policies"][-1]
    assert oracle["summary"]["success_rate"] == 1.0
    assert all(e["steps"] == e["oracle_steps"] for e in oracle["episodes"])
    # the same maps for every row: a map's path starts at its start cell in every row
    starts = {tuple(row["episodes"][1]["path"][0]) for row in data["policies"]}
    assert len(starts) == 1
    code, _, err = run_main(
        ["evaluate", str(run), "--count", "2", "--delta", "1", "--out", str(tmp_path / "d.json")],
        capsys,
    )
    assert code == 2 and "trained with a sensor" in err
    noisier = tmp_path / "noisier.json"
    code, _, err = run_main(
        ["evaluate", str(run), "--count", "2", "--set", "sensor.dropout=0.2", "--out",
         str(noisier)],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    again = json.loads(noisier.read_text())
    assert again["sensor"]["dropout"] == 0.2 and again["trained_sensor"]["dropout"] == 0.0
