"""``uavnav train`` and ``train_run``: the run folder's files, resume, and refusals."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from learn.tiny import MAX_STEPS, TINY_OVERRIDES, assert_unshaped_returns, pillar_grid
from uavnav.cli import app
from uavnav.errors import RunFolderError
from uavnav.jobs.train_run import train_run
from uavnav.learn.config import TrainConfig, train_config
from uavnav.run_folder import METRIC_COLUMNS

EPISODES, SEEDS = 60, 2  # past one progress chunk (50 episodes), so a run can stop midway
VARIANT = "dqn-rs"  # shaped learning signal, unshaped metrics: both checked below
#: The header line docs/run-folder.md promises.
DOCUMENTED_HEADER = "variant,seed,episode,reward,steps,loss,epsilon,success,success_rate,mean_q"


def cli_args(map_file: Path, out: Path, *extra: str) -> list[str]:
    args = ["train", str(map_file), "--variant", VARIANT, "--episodes", str(EPISODES)]
    args += ["--seeds", str(SEEDS), "--out", str(out), "--no-progress"]
    for item in TINY_OVERRIDES:
        args += ["--set", item]
    return [*args, *extra]


def same_config_as_cli() -> TrainConfig:
    return train_config(
        VARIANT, overrides=list(TINY_OVERRIDES), episodes=EPISODES, seeds=list(range(SEEDS))
    )


@pytest.fixture(scope="module")
def map_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return pillar_grid().save(tmp_path_factory.mktemp("map") / "pillar.npz")


@pytest.fixture(scope="module")
def cli_run(map_file: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "cli"
    result = CliRunner().invoke(app, cli_args(map_file, out))
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["seeds"] == [0, 1] and summary["episodes"] == EPISODES
    assert summary["astar_steps"] == 8
    return out


def read_metrics(folder: Path) -> list[dict[str, str]]:
    with open(folder / "metrics.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def test_cli_writes_the_documented_run_folder(cli_run: Path) -> None:
    for name in ("config.yaml", "manifest.json", "metrics.csv", "eval.json", "map.npz"):
        assert (cli_run / name).is_file(), name
    assert (cli_run / "checkpoints" / "state.npz").is_file()
    progress = json.loads((cli_run / "checkpoints" / "progress.json").read_text())
    assert progress == {"episodes_done": EPISODES}
    assert sorted(p.name for p in (cli_run / "tb").iterdir()) == ["seed_0", "seed_1"]
    manifest = json.loads((cli_run / "manifest.json").read_text())
    assert manifest["variant"] == VARIANT and manifest["seeds"] == [0, 1]
    assert manifest["map"]["shape"] == [4, 4, 3]

    header = (cli_run / "metrics.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == METRIC_COLUMNS
    assert (cli_run / "metrics.csv").read_text().startswith(DOCUMENTED_HEADER + "\n")
    rows = read_metrics(cli_run)
    assert len(rows) == SEEDS * EPISODES
    assert [(int(r["seed"]), int(r["episode"])) for r in rows] == [
        (s, e) for s in range(SEEDS) for e in range(1, EPISODES + 1)
    ]
    for seed in range(SEEDS):
        mine = [r for r in rows if int(r["seed"]) == seed]
        steps = np.array([float(r["steps"]) for r in mine])
        success = np.array([int(r["success"]) for r in mine])
        reward = np.array([float(r["reward"]) for r in mine])
        # Unshaped returns although dqn-rs learns from a shaped reward.
        assert_unshaped_returns(reward, steps, success, MAX_STEPS)
        rate = np.array([float(r["success_rate"]) for r in mine])
        window = [success[max(0, e - 99) : e + 1].mean() for e in range(EPISODES)]
        np.testing.assert_allclose(rate, window, rtol=1e-5)
        assert mine[0]["loss"] == "nan"  # no update before learning_starts


def test_cli_eval_json_has_the_documented_keys(cli_run: Path) -> None:
    grid = pillar_grid()
    ev = json.loads((cli_run / "eval.json").read_text())
    assert set(ev) == {"variant", "switches", "map", "astar_steps", "seeds"}
    assert ev["variant"] == VARIANT and ev["astar_steps"] == 8
    assert ev["map"]["start"] == [0, 0, 0] and ev["map"]["goal"] == [3, 3, 2]
    assert [s["seed"] for s in ev["seeds"]] == [0, 1]
    for s in ev["seeds"]:
        assert set(s) == {"seed", "success", "steps", "outcome", "path", "greedy_actions"}
        assert s["outcome"] in ("goal", "obstacle", "timeout")
        assert s["success"] == (s["outcome"] == "goal")
        path = np.array(s["path"])
        assert path[0].tolist() == [0, 0, 0] and len(path) == s["steps"] + 1
        field = np.array(s["greedy_actions"])
        assert field.shape == (4, 4, 3)
        np.testing.assert_array_equal(field[grid.occupancy], -1)
        assert set(np.unique(field[~grid.occupancy])) <= set(range(6))


@pytest.mark.slow  # two more compiled runs (≈ 10 s of CPU)
def test_stop_then_resume_equals_an_uninterrupted_run(
    cli_run: Path, map_file: Path, tmp_path: Path
) -> None:
    out = tmp_path / "resumed"
    cfg = same_config_as_cli()
    with pytest.raises(KeyboardInterrupt):
        train_run(pillar_grid(), cfg, out, progress=False, stop_after=50)
    assert json.loads((out / "checkpoints" / "progress.json").read_text()) == {"episodes_done": 50}
    assert not (out / "metrics.csv").exists()
    train_run(pillar_grid(), cfg, out, resume=True, progress=False)
    assert (out / "metrics.csv").read_text() == (cli_run / "metrics.csv").read_text()
    assert json.loads((out / "eval.json").read_text()) == json.loads(
        (cli_run / "eval.json").read_text()
    )


def test_resume_with_another_config_is_refused(cli_run: Path, map_file: Path) -> None:
    other = train_config(
        VARIANT,
        overrides=[*TINY_OVERRIDES, "learner.gamma=0.9"],
        episodes=EPISODES,
        seeds=list(range(SEEDS)),
    )
    with pytest.raises(RunFolderError, match=r"learner\.gamma"):
        train_run(pillar_grid(), other, cli_run, resume=True, progress=False)
    result = CliRunner().invoke(
        app, cli_args(map_file, cli_run, "--resume", "--set", "mdp.max_steps=5")
    )
    assert isinstance(result.exception, RunFolderError), result.output


def test_occupied_folder_without_force_is_refused(cli_run: Path, map_file: Path) -> None:
    before = (cli_run / "metrics.csv").read_text()
    with pytest.raises(RunFolderError, match="--force"):
        train_run(pillar_grid(), same_config_as_cli(), cli_run, progress=False)
    result = CliRunner().invoke(app, cli_args(map_file, cli_run))
    assert isinstance(result.exception, RunFolderError), result.output
    assert (cli_run / "metrics.csv").read_text() == before  # nothing was touched


def test_resume_of_an_empty_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(RunFolderError, match="no run to resume"):
        train_run(pillar_grid(), same_config_as_cli(), tmp_path / "nothing", resume=True)
