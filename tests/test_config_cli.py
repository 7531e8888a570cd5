"""`uavnav config KIND` prints commented YAML that loads back into the very same config."""

from __future__ import annotations

import pytest
import yaml
from typer.testing import CliRunner

from uavnav.cli import app
from uavnav.config.convert import from_dict
from uavnav.flight.mission import FlightConfig
from uavnav.jobs.compare import CompareConfig
from uavnav.learn.config import TrainConfig, train_config
from uavnav.learn.generalist import GeneralistConfig, generalist_config
from uavnav.plan.config import PlanConfig
from uavnav.report.config import ReportConfig


@pytest.mark.parametrize(
    ("kind", "cls", "expected"),
    [
        ("train", TrainConfig, lambda: train_config("dqn-rs")),
        ("compare", CompareConfig, CompareConfig),
        ("generalist", GeneralistConfig, generalist_config),
        ("flight", FlightConfig, FlightConfig),
        ("plan", PlanConfig, PlanConfig),
        ("report", ReportConfig, ReportConfig),
    ],
)
def test_printed_config_round_trips(kind: str, cls: type, expected) -> None:
    variant = ["--variant", "dqn-rs"] if kind == "train" else []  # the others have no variant
    result = CliRunner().invoke(app, ["config", kind, *variant])
    assert result.exit_code == 0, result.output
    assert "# " in result.output  # field docstrings are there as comments
    assert from_dict(cls, yaml.safe_load(result.output)) == expected()


def test_train_config_shows_the_variant_switches_commented_out() -> None:
    out = CliRunner().invoke(app, ["config", "train", "--variant", "proposed"]).output
    assert "  # replay: prioritized\n" in out and "  # tiebreak: true\n" in out
    assert yaml.safe_load(out)["learner"] is None  # the variant's name is the one truth


def test_a_printed_train_config_follows_an_edited_variant(tmp_path) -> None:
    out = CliRunner().invoke(app, ["config", "train", "--variant", "proposed"]).output
    edited = out.replace("variant: proposed", "variant: dqn").replace("# gamma: 0.99", "gamma: 0.9")
    path = tmp_path / "dqn.yaml"
    path.write_text(edited)
    cfg = train_config(None, str(path))
    assert cfg.variant == "dqn" and cfg.learner.replay == "none" and not cfg.learner.tiebreak
    assert cfg.learner.gamma == 0.9 and cfg.learner.l2 == 0.0


@pytest.mark.parametrize("kind", ["compare", "generalist", "flight", "plan", "report"])
def test_variant_is_refused_where_it_does_not_apply(kind: str, capsys) -> None:
    from uavnav.cli import main

    with pytest.raises(SystemExit) as exited:
        main(["config", kind, "--variant", "dqn"])
    out, err = capsys.readouterr()
    assert exited.value.code == 2 and out == ""
    assert err.startswith("error: ") and "--variant" in err and kind in err, err


def test_unknown_kind_is_refused() -> None:
    result = CliRunner().invoke(app, ["config", "nope"])
    assert result.exit_code != 0
    assert "unknown config kind" in str(result.exception)


# -- read_yaml: every bad --config file is one ConfigError naming the file ------------------------
def _config_error(tmp_path, data: bytes) -> str:
    from uavnav.config.user_files import read_yaml
    from uavnav.errors import ConfigError

    path = tmp_path / "run.yaml"
    path.write_bytes(data)
    with pytest.raises(ConfigError) as info:
        read_yaml(path)
    assert str(path) in str(info.value)
    return str(info.value)


def test_config_not_utf8_is_a_config_error(tmp_path) -> None:
    message = _config_error(tmp_path, b"seeds: 2\nlabel: caf\xe9\n")
    assert "is not UTF-8 text (byte 0xe9 at offset 19)" in message


def test_config_repeated_key_names_the_key_and_line(tmp_path) -> None:
    message = _config_error(tmp_path, b"learner:\n  lr: 0.1\n  gamma: 0.9\n  lr: 0.2\n")
    assert "line 4, column 3: duplicate key 'lr' (first given on line 2)" in message
    message = _config_error(tmp_path, b"seeds: 1\nepisodes: 3\nseeds: 2\n")
    assert "duplicate key 'seeds'" in message and "line 3" in message


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        (b"seeds: [1, 2\n", "line 2, column 1"),
        (b"- 1\n- 2\n", "must hold a mapping at the top level"),
        (b"learner:\n  1: 2\n", "key 1 inside 'learner' must be a string"),
        (b"yes: 1\n", "key True must be a string"),
        (b"a: 2024-13-45\n", "bad date '2024-13-45'"),
        (b"a: \x00\n", "special characters are not allowed"),
        (b"[" * 5000, "nested too deeply"),
    ],
)
def test_config_bad_yaml_is_one_line(tmp_path, data: bytes, expected: str) -> None:
    message = _config_error(tmp_path, data)
    assert expected in message and "\n" not in message


def test_config_folder_and_missing_file(tmp_path) -> None:
    from uavnav.config.user_files import read_yaml
    from uavnav.errors import ConfigError

    with pytest.raises(ConfigError, match="is a folder, not a file"):
        read_yaml(tmp_path)
    with pytest.raises(ConfigError, match="does not exist"):
        read_yaml(tmp_path / "nope.yaml")


def test_config_merge_keys_may_be_overridden(tmp_path) -> None:
    from uavnav.config.user_files import read_yaml, safe_load_unique

    path = tmp_path / "run.yaml"
    path.write_text("base: &b {lr: 0.1, gamma: 0.9}\nlearner:\n  <<: *b\n  lr: 0.2\n")
    assert read_yaml(path)["learner"] == {"lr": 0.2, "gamma": 0.9}
    assert safe_load_unique("", "x") is None


def test_train_with_a_non_utf8_config_prints_one_line(tmp_path, capsys) -> None:
    from uavnav.cli import main

    path = tmp_path / "run.yaml"
    path.write_bytes(b"seeds: 2\n# \xff\n")
    with pytest.raises(SystemExit) as info:
        main(["train", "--config", str(path), "--out", str(tmp_path / "run")])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: config file") and "not UTF-8" in err and "\n" not in err


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ("seeds=.inf", "seeds[0]"),
        ("episodes=.nan", "episodes"),
        ("episodes=1" + "0" * 400, "episodes"),
        ("learner.l2=1" + "0" * 400, "learner.l2"),
        ("learner.hidden=[1, 2", "learner.hidden"),
        ("learner.learning_rate=.nan", "learner.learning_rate"),
    ],
)
def test_values_no_number_can_hold_are_config_errors(override: str, field: str) -> None:
    from uavnav.errors import ConfigError

    with pytest.raises(ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
        train_config(None, overrides=[override])
