"""A finished run whose config.yaml is empty or cut short is named as damaged, not taken for an
unfinished run of the default config (whose --resume advice would train all over again)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from uavnav.cli import main
from uavnav.config.convert import to_dict
from uavnav.learn.generalist import generalist_config, observation_record
from uavnav.run_folder import versions


def finished_generalist(folder: Path, episodes: int) -> Path:
    """The files of a finished generalist run, without its training (no checkpoint needed:
    the config is read first)."""
    cfg = generalist_config(train={"episodes": episodes})
    folder.mkdir()
    (folder / "config.yaml").write_text(yaml.safe_dump(to_dict(cfg), sort_keys=False))
    manifest = {
        "kind": "generalist",
        "versions": versions(),
        "observation": observation_record(cfg.train.observation, cfg.maps.shape),
    }
    (folder / "manifest.json").write_text(json.dumps(manifest))
    (folder / "metrics.csv").write_text("episode\n")
    (folder / "checkpoints").mkdir()
    (folder / "checkpoints" / "progress.json").write_text(json.dumps({"episodes_done": episodes}))
    return folder


def cut_short(text: str) -> str:
    """The file as a crash while writing it might leave it: its first half, whole lines."""
    lines = text.splitlines(keepends=True)
    return "".join(lines[: len(lines) // 2])


@pytest.mark.parametrize(("damage", "says"), [(lambda t: "", "is empty"), (cut_short, "lacks")])
def test_evaluate_names_an_empty_or_cut_short_config(tmp_path: Path, capsys, damage, says) -> None:
    run = finished_generalist(tmp_path / "run", episodes=20)
    config = run / "config.yaml"
    config.write_text(damage(config.read_text()))
    with pytest.raises(SystemExit) as exited:
        main(["evaluate", str(run), "--count", "1", "--out", str(tmp_path / "e.json")])
    err = capsys.readouterr().err
    assert exited.value.code == 2, err
    assert f"{config} {says}" in err and "damaged" in err, err
    assert "unfinished" not in err and "--resume" not in err, err
