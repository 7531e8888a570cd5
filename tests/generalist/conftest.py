"""Tiny generalists, trained once per test session through the CLI (seconds, not minutes)."""

from __future__ import annotations

from pathlib import Path

import pytest


def _sets(*pairs: str) -> list[str]:
    return [arg for pair in pairs for arg in ("--set", pair)]


#: Tiny plain random maps and a small buffer, shared by both generalists.
SMALL = _sets(
    "maps.structures=[]",
    "maps.shape=[6,6,3]",
    "maps.density=0.1",
    "train.learner.buffer_size=256",
    "train.learner.batch_size=16",
    "train.learner.learning_starts=32",
    "train.mdp.max_steps=20",
)

#: The first generalist: the MLP on patches at δ 20.
TINY = SMALL + _sets(
    "train.learner.network=mlp", "train.learner.tiebreak_delta=20", "train.learner.hidden=[16]"
)


def _train(out: Path, extra: list[str]) -> Path:
    from typer.testing import CliRunner

    from uavnav.cli import app

    args = ["train-generalist", "--out", str(out), "--episodes", "30", "--train-maps", "4"]
    result = CliRunner().invoke(app, [*args, "--no-progress", *extra])
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="session")
def tiny_generalist(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _train(tmp_path_factory.mktemp("generalist") / "run", ["--seeds", "2", *TINY])


@pytest.fixture(scope="session")
def tiny_planner(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The default generalist (the value-iteration network, δ 0) on the tiny maps."""
    extra = SMALL + _sets("train.learner.plan_iterations=20")
    return _train(tmp_path_factory.mktemp("planner") / "run", extra)
