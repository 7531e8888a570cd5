"""``uavnav train-generalist`` passes only the options the user gave into generalist_config."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

import uavnav.jobs.train_generalist as job
from uavnav.cli import app
from uavnav.learn.generalist import GeneralistConfig


@pytest.fixture
def captured(monkeypatch: pytest.MonkeyPatch) -> list[GeneralistConfig]:
    """Replace training by recording the config the CLI built."""
    configs: list[GeneralistConfig] = []

    def fake_train(config: GeneralistConfig, out_dir: str, **_: object) -> Path:
        configs.append(config)
        return Path(out_dir)

    monkeypatch.setattr(job, "train_generalist", fake_train)
    return configs


def _run(*args: str) -> None:
    result = CliRunner().invoke(app, ["train-generalist", "--out", "unused", *args])
    assert result.exit_code == 0, result.output


def test_omitted_options_keep_the_generalist_defaults(captured: list[GeneralistConfig]) -> None:
    _run()
    (cfg,) = captured
    assert cfg.train.episodes == 1500 and cfg.train_maps == 256
    assert cfg.train.seeds == (0,) and cfg.train.variant == "proposed"


def test_given_options_win(captured: list[GeneralistConfig]) -> None:
    _run("-n", "30", "--train-maps", "4", "-k", "2", "-v", "dqn-er")
    (cfg,) = captured
    assert cfg.train.episodes == 30 and cfg.train_maps == 4
    assert cfg.train.seeds == (0, 1) and cfg.train.variant == "dqn-er"


def test_config_file_and_set_are_not_overridden(
    captured: list[GeneralistConfig], tmp_path: Path
) -> None:
    yaml = tmp_path / "gen.yaml"
    yaml.write_text("train_maps: 64\ntrain:\n  episodes: 700\n  seeds: [3, 4]\n")
    _run("--config", str(yaml), "--set", "train.episodes=800")
    (cfg,) = captured
    assert cfg.train.episodes == 800 and cfg.train_maps == 64 and cfg.train.seeds == (3, 4)


def test_help_states_the_real_defaults() -> None:
    result = CliRunner().invoke(app, ["train-generalist", "--help"], terminal_width=200)
    text = " ".join(result.output.split())
    assert "1500" in text and "256" in text
    assert "12000" not in text and "2048" not in text
