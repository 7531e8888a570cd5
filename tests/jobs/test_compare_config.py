"""`uavnav compare`'s learners: defaults ← variant switches ← `learner` ← `<variant>.learner`.

The bug these catch: `--set learner.l2=0.5` reached dqn, dqn-er and dqn-rs but not proposed,
whose preset was laid over the shared values.
"""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from uavnav.cli import app
from uavnav.config import load_config
from uavnav.config.convert import from_dict, to_dict
from uavnav.errors import ConfigError
from uavnav.jobs.compare import CompareConfig
from uavnav.learn.config import ABLATIONS, COMPARED_VARIANTS, VARIANTS, LearnerConfig, train_config


def learners(overrides: list[str], **given: object) -> dict[str, LearnerConfig]:
    cfg = load_config(CompareConfig, None, overrides, {"ablations": True, **given})
    return {v: cfg.train_config(v).learner for v in cfg.learners()}


def test_the_defaults_train_each_variant_as_its_preset() -> None:
    cfg = CompareConfig(ablations=True)
    for variant in (*COMPARED_VARIANTS, *ABLATIONS):
        assert cfg.train_config(variant) == train_config(variant, seeds=[0, 1, 2]), variant


def test_a_shared_learner_value_reaches_every_learner_after_its_preset() -> None:
    got = learners(["learner.l2=0.5"])
    assert set(got) == set(VARIANTS)
    for variant, learner in got.items():
        assert learner.l2 == 0.5, variant
        # the preset's other switches stay
        assert learner == train_config(variant, overrides=["learner.l2=0.5"]).learner, variant


def test_a_shared_switch_beats_every_preset() -> None:
    got = learners(["learner.replay=uniform", "learner.goal_emphasis=false"])
    assert {v: lc.replay for v, lc in got.items()} == dict.fromkeys(VARIANTS, "uniform")
    assert got["proposed"].tiebreak and got["dqn-rs"].reward_shaping


@pytest.mark.parametrize("variant", ["proposed", "proposed-plus", "proposed-no-l2", "dqn-er"])
def test_a_learner_of_its_own_gets_its_value_and_no_other_does(variant: str) -> None:
    got = learners([f"{variant}.learner.l2=0.25"])
    assert got[variant].l2 == 0.25
    for other, learner in got.items():
        if other != variant:
            assert learner.l2 == VARIANTS[other].get("l2", 0.0), other


def test_a_learners_own_value_beats_the_shared_one_wherever_it_was_given(tmp_path) -> None:
    got = learners(["learner.l2=0.5", "proposed.learner.l2=0.0"])
    assert got["proposed"].l2 == 0.0 and got["dqn"].l2 == 0.5
    path = tmp_path / "cmp.yaml"
    path.write_text("learner: {gamma: 0.9}\nproposed:\n  learner: {gamma: 0.8}\n")
    cfg = load_config(CompareConfig, path, ["learner.gamma=0.95"])
    assert cfg.train_config("proposed").learner.gamma == 0.8
    assert cfg.train_config("dqn").learner.gamma == 0.95


def test_the_record_round_trips_and_says_what_was_given() -> None:
    cfg = load_config(CompareConfig, None, ["learner.l2=1e-3", "proposed.learner.hidden=[8,8]"])
    record = to_dict(cfg)
    assert record["learner"] == {"l2": 0.001}  # as the field's type, not the string "1e-3"
    assert record["per_learner"] == {"proposed": {"hidden": [8, 8]}}
    assert from_dict(CompareConfig, record) == cfg


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["proposed.episodes=3"], "only proposed.learner.KEY"),
        (["dqn.learner.alpha=1"], r"dqn\.learner\.alpha"),
        (["learner.alpha=1"], r"learner\.alpha"),
        (["proposed.learner=3"], "proposed.learner must be a mapping"),
        (["dqn.learner.goal_emphasis=true"], "dqn: learner.goal_emphasis raises PER priorities"),
    ],
)
def test_bad_learner_settings_name_the_key(overrides: list[str], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_config(CompareConfig, None, overrides)


def test_a_learner_the_comparison_does_not_train_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"\['proposed-no-l2'\], which this comparison"):
        load_config(CompareConfig, None, ["proposed-no-l2.learner.l2=0"])


def test_the_command_line_reaches_every_learner(monkeypatch, tmp_path) -> None:
    seen = {}

    def fake_compare(grid, cfg, out, **kwargs):
        seen["cfg"] = cfg
        return tmp_path

    monkeypatch.setattr("uavnav.jobs.compare.compare", fake_compare)
    argv = ["compare", "paper", "--out", str(tmp_path / "c"), "--episodes", "20"]
    argv += ["--set", "learner.l2=0.5", "--set", "dqn-rs.learner.shaping_scale=3"]
    result = CliRunner().invoke(app, argv)
    assert result.exit_code == 0, result.output
    cfg = seen["cfg"]
    assert cfg.episodes == 20
    assert all(cfg.train_config(v).learner.l2 == 0.5 for v in cfg.learners())
    assert cfg.train_config("dqn-rs").learner.shaping_scale == 3.0
    assert cfg.train_config("proposed").learner.shaping_scale == 1.0


def test_the_run_record_holds_each_learners_effective_block() -> None:
    """config.yaml (``recorded()``) gives every learner its whole learner block, switches and
    given values resolved, so reading it does not depend on this version's presets."""
    cfg = load_config(CompareConfig, None, ["learner.l2=0.5", "proposed.learner.gamma=0.9"])
    record = to_dict(cfg.recorded())
    assert record["learner"] == {}
    assert list(record["per_learner"]) == list(cfg.learners())
    for variant in cfg.learners():
        assert record["per_learner"][variant] == to_dict(cfg.train_config(variant).learner)
    assert record["per_learner"]["dqn"]["replay"] == "none"  # the preset's switch, written out
    assert record["per_learner"]["proposed"]["gamma"] == 0.9


def test_a_saved_config_trains_the_same_learners(tmp_path, monkeypatch) -> None:
    """Round trip: `compare --config runs/X/config.yaml` resolves every learner's TrainConfig to
    the one the run trained, even after the presets change."""
    import yaml

    cfg = load_config(
        CompareConfig,
        None,
        ["learner.l2=0.5", "dqn-rs.learner.shaping_scale=3"],
        {"ablations": True},
    )
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(to_dict(cfg.recorded()), sort_keys=False))
    trained = {v: cfg.train_config(v) for v in cfg.learners()}
    monkeypatch.setitem(VARIANTS, "proposed", {**VARIANTS["proposed"], "tiebreak_delta": 7.0})
    assert cfg.train_config("proposed").learner.tiebreak_delta == 7.0  # the preset did change
    back = load_config(CompareConfig, path)
    assert back.learners() == cfg.learners()
    assert {v: back.train_config(v) for v in back.learners()} == trained
    assert back.train_config("proposed").learner.tiebreak_delta == 1.0
    assert to_dict(back.recorded()) == yaml.safe_load(path.read_text())  # a resume compares these


def test_the_command_line_repeats_a_saved_run(monkeypatch, tmp_path) -> None:
    import yaml

    cfg = load_config(CompareConfig, None, ["learner.l2=0.5"], {"variants": ["dqn", "proposed"]})
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(to_dict(cfg.recorded())))
    seen = {}

    def fake_compare(grid, got, out, **kwargs):
        seen["cfg"] = got
        return tmp_path

    monkeypatch.setattr("uavnav.jobs.compare.compare", fake_compare)
    argv = ["compare", "paper", "--out", str(tmp_path / "c"), "--config", str(path)]
    result = CliRunner().invoke(app, argv)
    assert result.exit_code == 0, result.output
    assert {v: seen["cfg"].train_config(v) for v in ("dqn", "proposed")} == {
        v: cfg.train_config(v) for v in ("dqn", "proposed")
    }


def test_a_shared_value_a_saved_block_would_undo_is_refused(tmp_path) -> None:
    import yaml

    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(to_dict(CompareConfig(variants=("dqn",)).recorded())))
    with pytest.raises(ConfigError, match=r"learner\.l2 = 0\.5 would not reach dqn.*dqn\.learner"):
        load_config(CompareConfig, path, ["learner.l2=0.5"])
    assert (
        load_config(CompareConfig, path, ["dqn.learner.l2=0.5"]).train_config("dqn").learner.l2
        == 0.5
    )
