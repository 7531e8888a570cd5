"""End to end: `uavnav compare` on a tiny map writes every promised file, and the report's
numbers are the ones recomputed here from metrics.csv and eval.json."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from uavnav.cli import app
from uavnav.maps.grid import GridMap
from uavnav.records.summary_file import read_summary

#: Trains or runs whole commands: `make test-slow` (and .ci/run) runs these.
pytestmark = pytest.mark.slow

VARIANTS = ("dqn", "dqn-er", "dqn-rs", "proposed", "proposed-plus")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from typer.testing import CliRunner

    root = tmp_path_factory.mktemp("compare")
    occ = np.zeros((5, 5, 3), dtype=bool)
    occ[2, 1:4, 0:2] = True
    GridMap(occ, start=(0, 2, 0), goal=(4, 2, 0)).save(root / "tiny.npz")
    out = root / "run"
    result = CliRunner().invoke(
        app,
        [
            "compare",
            str(root / "tiny.npz"),
            "--seeds",
            "2",
            "--episodes",
            "60",
            "--out",
            str(out),
            "--no-progress",
            "--set",
            "learner.buffer_size=1024",
            "--set",
            "learner.learning_starts=64",
            "--set",
            "mdp.max_steps=40",
            "--set",
            "learner.epsilon_decay=0.05",
        ],
    )
    assert result.exit_code == 0, result.output
    return out


def test_every_file_exists(run_dir: Path) -> None:
    for name in (
        "config.yaml",
        "manifest.json",
        "map.npz",
        "references.json",
        "report.md",
        "report.html",
        "summary.json",
        "viewer.html",
        "animation.gif",
    ):
        assert (run_dir / name).is_file(), name
    for v in VARIANTS:
        for name in ("metrics.csv", "eval.json", "config.yaml", "manifest.json"):
            assert (run_dir / "train" / v / name).is_file(), (v, name)
        assert (run_dir / "train" / v / "checkpoints" / "state.npz").is_file()
        assert any((run_dir / "train" / v / "tb").rglob("events.*"))
        assert (run_dir / "flight" / f"{v}.json").is_file()
        assert (run_dir / "figures" / f"curves_{v}.png").is_file()
        assert (run_dir / "figures" / f"views_{v}.png").is_file()


def test_pngs_are_real_images(run_dir: Path) -> None:
    pngs = sorted((run_dir / "figures").glob("*.png"))
    assert len(pngs) >= 2 * len(VARIANTS) + 3
    for png in pngs:
        with Image.open(png) as im:
            assert im.format == "PNG"
            assert im.width >= 400 and im.height >= 300, png
            pixels = np.asarray(im.convert("L"), dtype=float)
            assert pixels.std() > 5.0, f"{png} looks blank"


def _metrics(path: Path) -> dict[int, dict[str, np.ndarray]]:
    rows = list(csv.DictReader(path.open()))
    seeds: dict[int, dict[str, list[float]]] = {}
    for row in rows:
        d = seeds.setdefault(int(row["seed"]), {"success": [], "reward": []})
        d["success"].append(float(row["success"]))
        d["reward"].append(float(row["reward"]))
    return {s: {k: np.array(v) for k, v in d.items()} for s, d in seeds.items()}


def test_report_numbers_match_the_raw_files(run_dir: Path) -> None:
    summary = read_summary(run_dir / "summary.json")
    refs = json.loads((run_dir / "references.json").read_text())
    for v in VARIANTS:
        entry = summary.learners[v]
        window = min(100, 60)
        metrics = _metrics(run_dir / "train" / v / "metrics.csv")
        evaluation = json.loads((run_dir / "train" / v / "eval.json").read_text())
        expected_rate = [metrics[s]["success"][-window:].mean() for s in sorted(metrics)]
        np.testing.assert_allclose(entry.final_success_rate.values, expected_rate)
        expected_return = [metrics[s]["reward"][-window:].mean() for s in sorted(metrics)]
        np.testing.assert_allclose(entry.final_return.values, expected_return, rtol=1e-6)
        greedy = [float(e["success"]) for e in evaluation["seeds"]]
        np.testing.assert_allclose(entry.greedy_success.values, greedy)
        assert entry.astar_steps == refs["astar"]["steps"] == evaluation["astar_steps"]
        flights = json.loads((run_dir / "flight" / f"{v}.json").read_text())
        assert len(flights) == sum(e["success"] for e in evaluation["seeds"])
        for f in flights:
            assert f["label"] == v and np.isfinite(f["rmse_m"])
    report = (run_dir / "report.md").read_text()
    for v in VARIANTS:
        assert f"**{v}**" in report
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert f"uavnav {manifest['versions']['uavnav']}" in report
    assert f"jax {manifest['versions']['jax']}" in report


def test_report_rebuilds_without_training(run_dir: Path) -> None:
    from typer.testing import CliRunner

    (run_dir / "report.md").unlink()
    result = CliRunner().invoke(app, ["report", str(run_dir)])
    assert result.exit_code == 0, result.output
    assert (run_dir / "report.md").is_file()


def test_refuses_an_occupied_folder(run_dir: Path) -> None:
    from typer.testing import CliRunner

    result = CliRunner().invoke(app, ["compare", "paper", "--out", str(run_dir)])
    assert result.exit_code != 0
    assert "already holds files" in str(result.exception) + result.output


def test_learning_vs_rule_agrees_with_the_seeds_own_rollouts(run_dir: Path) -> None:
    """The compiled roll-out (delta probe at the learner's own δ) and the Python roll-out of
    eval.json are two implementations of one greedy policy: same success and steps per seed."""
    ev = json.loads((run_dir / "train" / "proposed" / "eval.json").read_text())
    lvr = ev["learning_vs_rule"]
    own = next(p for p in lvr["delta_probe"] if p["delta"] == lvr["tiebreak_delta"])
    for seed, probed in zip(ev["seeds"], own["seeds"], strict=True):
        assert probed["seed"] == seed["seed"]
        assert (probed["success"], probed["steps"]) == (seed["success"], seed["steps"])
    assert all(0.0 <= a <= 1.0 for a in lvr["rule_agreement"])
    for variant in ("dqn", "dqn-er", "dqn-rs"):  # no tie-break: nothing to tell apart
        assert "learning_vs_rule" not in json.loads(
            (run_dir / "train" / variant / "eval.json").read_text()
        )
    refs = json.loads((run_dir / "references.json").read_text())
    for key in ("rule", "rule_memory"):  # cells and lengths exactly when the rule arrives
        rule = refs[key]
        assert ("cells" in rule) == ("length" in rule) == rule["success"]
        assert rule["outcome"] == ("goal" if rule["success"] else "timeout")
        if rule["success"]:
            assert rule["cells"][0] == [0, 2, 0] and rule["cells"][-1] == [4, 2, 0]
    rule = read_summary(run_dir / "summary.json").references.rule
    assert rule is not None and rule.steps == refs["rule"]["steps"]
    assert "Learned or rule?" in (run_dir / "report.md").read_text()


def test_the_saved_config_repeats_the_learners_and_each_has_its_card(run_dir: Path) -> None:
    """`--config DIR/config.yaml` resolves every learner to the TrainConfig it trained with, and
    summary.json's card is the one of that config; value iteration on the MDP's rewards is a
    reference beside A*."""
    from uavnav.config import load_config
    from uavnav.jobs.compare import CompareConfig
    from uavnav.learn.card import learner_card
    from uavnav.learn.config import TrainConfig
    from uavnav.learn.policy import read_run_config

    again = load_config(CompareConfig, run_dir / "config.yaml")
    raw = json.loads((run_dir / "summary.json").read_text())
    summary = read_summary(run_dir / "summary.json")
    for v in VARIANTS:
        trained = read_run_config(run_dir / "train" / v / "config.yaml", TrainConfig)
        assert again.train_config(v) == trained, v
        card = learner_card(trained, (5, 5, 3))
        assert summary.learners[v].card == card, v
        assert raw["learners"][v]["card"] == card.to_json(), v
    plus = summary.learners["proposed-plus"].card
    assert plus is not None and plus.learned_parameters == 9
    refs = summary.references
    assert refs.mdp_planning is not None
    assert refs.mdp_planning.success and refs.mdp_planning.steps == refs.astar.steps
