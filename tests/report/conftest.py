"""One synthetic compare run, reported once per session through the CLI (figures are slow)."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from uavnav.cli import app
from uavnav.report.config import ReportConfig

from .synthetic_run import write_run

#: Settings the session's report is built with (small animation, fewer resamples: fast).
SETTINGS = {"animation_frames": 6, "resamples": 400, "success_window": 10, "smoothing_window": 5}


@pytest.fixture(scope="session")
def report_config() -> ReportConfig:
    return ReportConfig(**SETTINGS)


@pytest.fixture(scope="session")
def reported_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny 5×5×3 map, 2 learners × 2 seeds × 30 episodes, after `uavnav report DIR`."""
    root = write_run(tmp_path_factory.mktemp("run") / "compare")
    args = ["report", str(root)]
    for key, value in SETTINGS.items():
        args += ["--set", f"{key}={value}"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output + repr(result.exception)
    assert "report written" in result.output
    return root
