"""``uavnav train --config X.yaml --variant Y`` where X names another variant: the flag, the
later layer, wins, its switches replace the file's variant's, the run's config.yaml,
manifest.json and eval.json name the variant and switches that trained, and one line says so."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from learn.tiny import TINY_OVERRIDES, pillar_grid
from uavnav.cli import app
from uavnav.config.convert import to_dict
from uavnav.learn.config import learner_switches, train_config, variant_learner


def recorded_config(tmp_path: Path, variant: str, **learner: object) -> Path:
    """A config.yaml as a ``variant`` run records it: every field, its whole learner block."""
    data = to_dict(train_config(variant, overrides=list(TINY_OVERRIDES)))
    data["learner"].update(learner)
    path = tmp_path / f"{variant}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_flag_trains_its_own_switches_and_every_file_says_so(tmp_path):
    grid_file = pillar_grid().save(tmp_path / "pillar.npz")
    dqn_file = recorded_config(tmp_path, "dqn")
    out = tmp_path / "run"
    args = ["train", str(grid_file), "--config", str(dqn_file), "--variant", "proposed"]
    result = CliRunner().invoke(app, [*args, "-n", "3", "--out", str(out), "--no-progress"])
    assert result.exit_code == 0, result.output
    notes = result.stderr.strip().splitlines()
    assert len(notes) == 1, notes
    assert notes[0].startswith(f"note: --variant proposed replaces {dqn_file}'s variant dqn")
    assert 'replay="none"' in notes[0] and 'replay="prioritized"' in notes[0]

    config = yaml.safe_load((out / "config.yaml").read_text())
    manifest = json.loads((out / "manifest.json").read_text())
    evaluation = json.loads((out / "eval.json").read_text())
    proposed = learner_switches(variant_learner("proposed"))
    assert config["variant"] == manifest["variant"] == evaluation["variant"] == "proposed"
    recorded = {key: config["learner"][key] for key in proposed}
    assert recorded == manifest["switches"] == evaluation["switches"] == proposed
    assert config["learner"]["buffer_size"] == 256  # the file's other values stay
    assert json.loads(result.stdout.strip().splitlines()[-1])["variant"] == "proposed"


def test_a_switch_the_file_set_itself_stays_and_the_line_names_it(tmp_path):
    notes: list[str] = []
    path = recorded_config(tmp_path, "dqn", l2=0.5)
    cfg = train_config("proposed", str(path), note=notes.append)
    assert cfg.variant == "proposed"
    assert cfg.learner.l2 == 0.5  # set by hand over dqn's 0: a value given wins over a preset
    assert (cfg.learner.replay, cfg.learner.tiebreak, cfg.learner.goal_emphasis) == (
        "prioritized",
        True,
        True,
    )
    assert len(notes) == 1 and notes[0].endswith("kept as the file sets them: l2=0.5")


def test_set_variant_is_a_later_layer_too(tmp_path):
    notes: list[str] = []
    cfg = train_config(
        None, str(recorded_config(tmp_path, "proposed")), ["variant=dqn"], note=notes.append
    )
    assert cfg.variant == "dqn"
    assert learner_switches(cfg.learner) == learner_switches(variant_learner("dqn"))
    assert notes and notes[0].startswith("--set variant=dqn replaces")


@pytest.mark.parametrize("flag", [(), ("--variant", "dqn")])
def test_no_line_when_the_flag_changes_nothing(tmp_path, flag, monkeypatch):
    from types import SimpleNamespace

    seen = {}

    def fake_train_run(grid, cfg, out, **kwargs):
        seen["cfg"] = cfg
        return SimpleNamespace(
            env_steps=0, seconds=0.0, evaluation=SimpleNamespace(seeds=[], astar_steps=0)
        )

    monkeypatch.setattr("uavnav.jobs.train_run.train_run", fake_train_run)
    path = recorded_config(tmp_path, "dqn")
    args = ["train", "paper", "--config", str(path), *flag, "--out", str(tmp_path / "t")]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert result.stderr == ""
    assert seen["cfg"].variant == "dqn" and seen["cfg"].learner.replay == "none"
