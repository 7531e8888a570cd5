"""``uavnav report DIR``: rebuild the figures and report of a finished compare run."""

from __future__ import annotations

from pathlib import Path

import typer

from uavnav.cli import options
from uavnav.config import load_config
from uavnav.report.config import ReportConfig


def report(
    run_dir: Path = typer.Argument(..., metavar="DIR", help="A finished `uavnav compare` folder."),
    config: Path | None = options.config_option("ReportConfig", "report"),
    overrides: list[str] = options.set_option("ReportConfig", "smoothing_window=50"),
) -> None:
    """Rebuild figures/, animation.gif, viewer.html, summary.json and report.md/.html."""
    from uavnav.report.report import build_report  # matplotlib and SciPy: only when run

    settings = load_config(ReportConfig, config, overrides)
    path = build_report(run_dir, settings)
    typer.echo(f"report written: {path}")
