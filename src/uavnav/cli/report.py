"""``uavnav report DIR``: rebuild the figures and report of a finished compare run."""

from __future__ import annotations

from pathlib import Path

import typer

from uavnav.config import from_dict, parse_overrides
from uavnav.report import ReportConfig, build_report


def report(
    run_dir: Path = typer.Argument(..., metavar="DIR", help="A finished `uavnav compare` folder."),
    overrides: list[str] = typer.Option(
        [], "--set", help="Report setting as key=value, e.g. --set smoothing_window=50."
    ),
) -> None:
    """Rebuild figures/, animation.gif, viewer.html, summary.json and report.md/.html."""
    config = from_dict(ReportConfig, parse_overrides(overrides), "report")
    path = build_report(run_dir, config)
    typer.echo(f"report written: {path}")
