"""``uavnav config``: every config field with its default and what it means."""

from __future__ import annotations

import typer

from uavnav.learn.config import DEFAULT_VARIANT


def config(
    kind: str = typer.Argument(
        "train",
        metavar="KIND",
        help="Which config: train, compare, generalist, flight, navigate, plan or report.",
    ),
    variant: str | None = typer.Option(
        None,
        "--variant",
        "-v",
        help=f"For train only: the preset whose switches to show [default: {DEFAULT_VARIANT}].",
    ),
) -> None:
    """Print a config as commented YAML (defaults marked "assumed" are our choices); edit it and
    pass it back with --config FILE, or change single fields with --set key=value."""
    from uavnav.config.describe import commented_yaml
    from uavnav.errors import ConfigError
    from uavnav.flight.mission import FlightConfig
    from uavnav.jobs.compare import CompareConfig
    from uavnav.jobs.navigate import NavigateConfig
    from uavnav.learn.config import train_config
    from uavnav.learn.generalist import generalist_config
    from uavnav.plan.config import PlanConfig
    from uavnav.report.config import ReportConfig

    builders = {
        "train": lambda: train_config(variant),
        "compare": CompareConfig,
        "generalist": generalist_config,
        "flight": FlightConfig,
        "navigate": NavigateConfig,
        "plan": PlanConfig,
        "report": ReportConfig,
    }
    if kind not in builders:
        raise ConfigError(f"unknown config kind {kind!r}; choose one of {sorted(builders)}")
    if variant is not None and kind != "train":
        hint = (
            "; a generalist's is train.variant in the printed file" if kind == "generalist" else ""
        )
        raise ConfigError(f"--variant applies only to `uavnav config train`, not to {kind!r}{hint}")
    typer.echo(commented_yaml(builders[kind]()))
