"""The flags every command spells alike (--config, --set, --seeds, --episodes, --out, --resume,
--force, --progress, --workers), each declared once, and what the training commands share
behind them: the flags typed as the top config layer, and a run that can be interrupted."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import typer

from uavnav.cli import ctrl_c
from uavnav.errors import ConfigError, RunInterrupted
from uavnav.workers import WorkerFailed, available_cores


def config_option(record: str, kind: str) -> typer.models.OptionInfo:
    """``--config FILE``: the YAML layer of :func:`~uavnav.config.load_config` (above the
    defaults and preset, below ``--set`` and the flags), the same flag in every command."""
    return typer.Option(
        None,
        "--config",
        "-c",
        help=f"YAML file of {record} fields (`uavnav config {kind}` prints one); --set and the "
        "flags given on the line win over it.",
    )


def set_option(record: str, example: str, note: str = "") -> typer.models.OptionInfo:
    """``--set KEY=VALUE`` (repeatable): the override layer of
    :func:`~uavnav.config.load_config`, above ``--config``."""
    return typer.Option(
        [],
        "--set",
        help=f"Override a {record} field, e.g. --set {example} (repeatable){note}.",
    )


def seeds_option(default: int, what: str = "run under vmap") -> typer.models.OptionInfo:
    """``--seeds K``: seeds 0..K-1 (:func:`given_run_size` turns K into the list)."""
    return typer.Option(
        None, "--seeds", "-k", help=f"Number of seeds (0..K-1), {what} [default: {default}]."
    )


def episodes_option(default: int) -> typer.models.OptionInfo:
    """``--episodes N``: training episodes per seed."""
    return typer.Option(
        None, "--episodes", "-n", help=f"Training episodes per seed [default: {default}]."
    )


def out_option(what: str, default: Any = ...) -> typer.models.OptionInfo:
    """``--out``/``-o``: what the command writes (``what``); required unless ``default``."""
    return typer.Option(default, "--out", "-o", help=what)


def resume_option() -> typer.models.OptionInfo:
    """``--resume``: continue the run a kill or a crash stopped (see :func:`resumable`)."""
    return typer.Option(False, "--resume", help="Continue the interrupted run in --out.")


def force_option(what: str) -> typer.models.OptionInfo:
    """``--force``: replace what ``--out`` already holds — only ``what``, never more."""
    return typer.Option(False, "--force", help=f"Replace {what}.")


def progress_option(default: bool = True, what: str = "") -> typer.models.OptionInfo:
    """``--progress/--no-progress``: the tqdm bars on stderr (``what``: which bars)."""
    return typer.Option(default, "--progress/--no-progress", help=f"Show progress bars{what}.")


def workers_option(what: str) -> typer.models.OptionInfo:
    """``--workers N``: how many ``what`` train at once, each in a process of its own; unset,
    one per core (the help says how many cores this machine gives)."""
    return typer.Option(
        None,
        "--workers",
        "-j",
        min=1,
        help=f"Worker processes: {what} trained at once, one per process [default: all cores, "
        f"{available_cores()} here; 1 when JAX runs on a GPU]. 1: one after another in this "
        "process. The results are the same bits for any number.",
    )


def workers_or_cores(workers: int | None) -> int:
    """The ``--workers`` value; when it was not given, all cores on a CPU, and 1 on a GPU,
    which one process keeps busy by itself (and where each process would claim most of its
    memory)."""
    if workers is not None:
        return workers
    import jax

    return available_cores() if jax.default_backend() == "cpu" else 1


def note(line: str) -> None:
    """One ``note:`` line on stderr: something the command did that the user should know of
    (stdout keeps its JSON)."""
    typer.echo(f"note: {line}", err=True)


def given_run_size(seeds: int | None, episodes: int | None) -> dict[str, object]:
    """The config fields set by ``--seeds K`` (seeds 0..K-1) and ``--episodes N``, only those
    the user gave: they override ``--config`` and ``--set``, while unset flags mask nothing."""
    given: dict[str, object] = {}
    if seeds is not None:
        if seeds < 1:
            raise ConfigError(f"--seeds must be ≥ 1, got {seeds}")
        given["seeds"] = list(range(seeds))
    if episodes is not None:
        given["episodes"] = episodes
    return given


def given_flags(flags: dict[str, Any]) -> dict[str, Any]:
    """The (nested) config fields of the flags the user typed, the last layer of
    :func:`~uavnav.config.load_config`: a flag left out (None) masks nothing below it."""
    given: dict[str, Any] = {}
    for key, value in flags.items():
        if isinstance(value, dict):
            value = given_flags(value)
        if value is not None and value != {}:
            given[key] = value
    return given


def resume_command(argv: list[str] | None = None, *, add_resume: bool = True) -> str:
    """The command line that continues this one: the same arguments without ``--force``, with
    ``--resume`` added (``add_resume``; a sweep resumes by being run again)."""
    import shlex

    args = list(sys.argv if argv is None else argv)
    rest = [a for a in args[1:] if a != "--force"]
    if add_resume and "--resume" not in rest:
        rest.append("--resume")
    return shlex.join(["uavnav", *rest])


def _finish_in_flight() -> None:
    """Wait for the computations JAX still runs asynchronously, so none is cut off by the
    exit (the last good checkpoint is already on disk: checkpoints are written atomically)."""
    jax = sys.modules.get("jax")
    if jax is None:
        return
    for array in jax.live_arrays():
        with contextlib.suppress(Exception):
            array.block_until_ready()


@contextlib.contextmanager
def resumable(out: str | Path, *, rerun: bool = False) -> Iterator[None]:
    """Turn Ctrl-C during a run into :class:`~uavnav.errors.RunInterrupted`, whose one line says
    what ``out`` kept and the command that continues it (``rerun``: the same command, for sweeps,
    which skip finished cells); a :class:`~uavnav.workers.WorkerFailed` gets the same hint.

    Whenever Ctrl-C comes, it is raised in uavnav's own code (:mod:`uavnav.cli.ctrl_c`): never
    lost in a garbage-collector callback, never unwinding JAX half-way through a compile."""
    try:
        with ctrl_c.armed():
            yield
    except KeyboardInterrupt:
        _finish_in_flight()
        how = resume_command(add_resume=not rerun)
        raise RunInterrupted(
            f"{out} keeps every finished part and its last checkpoint; continue with: {how}"
        ) from None
    except WorkerFailed as exc:
        how = resume_command(add_resume=not rerun)
        raise WorkerFailed(
            f"{exc}; the other workers were stopped, {out} keeps every finished part and its "
            f"last checkpoint; continue with: {how}"
        ) from None
