"""`uavnav train`'s layers, end to end from the command line: defaults ← the variant's switches
← --config ← --set ← the flags, as docs/configuration.md follows them."""

from __future__ import annotations

from types import SimpleNamespace

from typer.testing import CliRunner

from uavnav.cli import app
from uavnav.learn.config import VARIANTS


def run_train(monkeypatch, tmp_path, *args: str):
    """The TrainConfig `uavnav train ARGS` would train, caught before any training."""
    seen = {}

    def fake_train_run(grid, cfg, out, **kwargs):
        seen["cfg"] = cfg
        return SimpleNamespace(
            env_steps=0, seconds=0.0, evaluation=SimpleNamespace(seeds=[], astar_steps=0)
        )

    monkeypatch.setattr("uavnav.jobs.train_run.train_run", fake_train_run)
    result = CliRunner().invoke(app, ["train", "paper", "--out", str(tmp_path / "t"), *args])
    assert result.exit_code == 0, result.output
    return seen["cfg"]


def test_set_beats_the_variants_switch_and_the_rest_stays_the_preset(monkeypatch, tmp_path):
    cfg = run_train(
        monkeypatch, tmp_path, "--variant", "proposed-no-l2", "--set", "learner.l2=1e-3"
    )
    assert cfg.variant == "proposed-no-l2"
    assert cfg.learner.l2 == 1e-3  # the preset has no L2; the explicit value wins
    for key, value in VARIANTS["proposed-no-l2"].items():
        assert getattr(cfg.learner, key) == value, key


def test_each_layer_wins_over_the_one_below(monkeypatch, tmp_path):
    yaml_file = tmp_path / "c.yaml"
    yaml_file.write_text("variant: dqn-er\nepisodes: 30\nlearner:\n  l2: 0.5\n  gamma: 0.9\n")
    cfg = run_train(
        monkeypatch,
        tmp_path,
        *("--config", str(yaml_file), "--set", "learner.l2=0.25", "--set", "episodes=40"),
        *("--episodes", "50"),
    )
    assert cfg.variant == "dqn-er" and cfg.learner.replay == "uniform"  # from the YAML's variant
    assert cfg.learner.gamma == 0.9  # YAML over the default
    assert cfg.learner.l2 == 0.25  # --set over the YAML
    assert cfg.episodes == 50  # the flag over --set and the YAML
