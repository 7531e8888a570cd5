"""The ``uavnav`` command line: it only wires the modules of the pipeline together.

Each command group lives in a module of this package; errors caused by user input
(:class:`~uavnav.errors.UavnavError`) are printed as one line and exit with status 2.
"""

from __future__ import annotations

import sys

import typer

from uavnav.errors import UavnavError

app = typer.Typer(
    name="uavnav",
    help="3D occupancy grid → learned path → minimum-snap trajectory → quadrotor flight.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _register() -> None:
    # One line per command module (keep this block sorted).
    from uavnav.cli import compare as compare_cli
    from uavnav.cli import config as config_cli
    from uavnav.cli import evaluate as evaluate_cli
    from uavnav.cli import fly as fly_cli
    from uavnav.cli import map as map_cli
    from uavnav.cli import plan as plan_cli
    from uavnav.cli import report as report_cli
    from uavnav.cli import sweep as sweep_cli
    from uavnav.cli import train as train_cli
    from uavnav.cli import trajectory as trajectory_cli

    app.command("compare")(compare_cli.compare)
    app.command("config")(config_cli.config)
    app.command("evaluate")(evaluate_cli.evaluate)
    app.command("fly")(fly_cli.fly)
    app.add_typer(map_cli.app, name="map")
    app.command("plan")(plan_cli.plan)
    app.command("report")(report_cli.report)
    app.command("sweep")(sweep_cli.sweep)
    app.command("train")(train_cli.train)
    app.command("train-generalist")(evaluate_cli.train_generalist)
    app.command("trajectory")(trajectory_cli.trajectory)


_register()


def main() -> None:
    """Entry point: run the app, turning input errors into one clear line and exit status 2."""
    try:
        app(standalone_mode=False)
    except UavnavError as exc:
        typer.secho(f"error: {exc}", err=True, fg=typer.colors.RED)
        sys.exit(2)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except typer.Abort:
        typer.secho("aborted", err=True)
        sys.exit(130)
    except Exception as exc:  # click usage errors arrive here in non-standalone mode
        import click

        if isinstance(exc, click.ClickException):
            exc.show()
            sys.exit(exc.exit_code)
        raise
