"""`uavnav config KIND` prints commented YAML that loads back into the very same config."""

from __future__ import annotations

import pytest
import yaml
from typer.testing import CliRunner

from uavnav.cli import app
from uavnav.compare import CompareConfig
from uavnav.config import from_dict
from uavnav.flight.mission import FlightConfig
from uavnav.learn.config import TrainConfig, train_config
from uavnav.learn.generalize import GeneralistConfig, generalist_config


@pytest.mark.parametrize(
    ("kind", "cls", "expected"),
    [
        ("train", TrainConfig, lambda: train_config("dqn-rs")),
        ("compare", CompareConfig, CompareConfig),
        ("generalist", GeneralistConfig, generalist_config),
        ("flight", FlightConfig, FlightConfig),
    ],
)
def test_printed_config_round_trips(kind: str, cls: type, expected) -> None:
    result = CliRunner().invoke(app, ["config", kind, "--variant", "dqn-rs"])
    assert result.exit_code == 0, result.output
    assert "# " in result.output  # field docstrings are there as comments
    assert from_dict(cls, yaml.safe_load(result.output)) == expected()


def test_train_config_shows_the_variant_switches() -> None:
    out = CliRunner().invoke(app, ["config", "train", "--variant", "proposed"]).output
    data = yaml.safe_load(out)
    assert data["learner"]["replay"] == "prioritized" and data["learner"]["tiebreak"] is True


def test_unknown_kind_is_refused() -> None:
    result = CliRunner().invoke(app, ["config", "nope"])
    assert result.exit_code != 0
    assert "unknown config kind" in str(result.exception)
