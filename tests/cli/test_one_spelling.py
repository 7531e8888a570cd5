"""One spelling per option across the commands: a long flag has one short form (or none) and
one kind of value everywhere, a short flag names one long flag, and the choices of an option are
read from the ``Literal`` they mirror, not copied."""

from __future__ import annotations

import enum
import inspect
import pathlib
import types
import typing
from collections import defaultdict
from collections.abc import Iterator
from typing import Any, get_args

import typer.main

from uavnav import cli
from uavnav.cli import app
from uavnav.jobs.sweep import SweepBackend
from uavnav.plan.config import PlannerName
from uavnav.plan.navigators import REFERENCE_NAMES, ReferenceName
from uavnav.trajectory.min_snap import YawMode


def options() -> Iterator[tuple[str, Any]]:
    """(command, option) of every command of the app, sub-commands included."""

    def walk(command: Any, name: str) -> Iterator[tuple[str, Any]]:
        if hasattr(command, "commands"):
            for sub_name, sub in command.commands.items():
                yield from walk(sub, f"{name} {sub_name}".strip())
            return
        for param in command.params:
            if param.param_type_name == "option":
                yield name, param

    yield from walk(typer.main.get_command(app), "")


def value_kind(option: Any) -> str:
    """What an option takes: a flag, a number, a word from a list, text (names and paths alike)."""
    if option.is_flag:
        return "flag"
    annotation = option.type_descriptor.annotation
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        (annotation,) = [a for a in get_args(annotation) if a is not type(None)]
    if typing.get_origin(annotation) is list:
        return f"repeated {value_kind_of(get_args(annotation)[0])}"
    return value_kind_of(annotation)


def value_kind_of(annotation: Any) -> str:
    if typing.get_origin(annotation) is typing.Literal:
        return "choice"
    if annotation in (str, pathlib.Path):
        return "text"
    return annotation.__name__


def test_a_long_option_has_one_short_form_and_one_kind_of_value():
    shorts: dict[str, set[tuple[str, ...]]] = defaultdict(set)
    kinds: dict[str, set[str]] = defaultdict(set)
    where: dict[str, list[str]] = defaultdict(list)
    for command, option in options():
        long = next(o for o in option.opts if o.startswith("--"))
        shorts[long].add(tuple(sorted(o for o in option.opts if not o.startswith("--"))))
        kinds[long].add(value_kind(option))
        where[long].append(command)
    assert {k: v for k, v in shorts.items() if len(v) > 1} == {}, where
    assert {k: v for k, v in kinds.items() if len(v) > 1} == {}, where
    assert shorts["--out"] == {("-o",)}  # every command that writes names it alike
    assert kinds["--maps"] == {"text"}  # maps, never a count of them (that is --train-maps)


def test_a_short_option_names_one_long_option():
    longs: dict[str, set[str]] = defaultdict(set)
    for _, option in options():
        long = next(o for o in option.opts if o.startswith("--"))
        for short in option.opts:
            if not short.startswith("--"):
                longs[short].add(long)
    assert {k: v for k, v in longs.items() if len(v) > 1} == {}
    assert longs["-n"] == {"--episodes"}


def test_a_count_of_seeds_or_episodes_shows_its_default():
    for command, option in options():
        if option.opts[0] in ("--seeds", "--episodes", "--count", "--train-maps"):
            shown = option.default is not None and option.show_default is not False  # by typer
            assert shown or "[default: " in option.help, (command, option.opts)


def test_choices_are_read_from_the_literals_they_mirror():
    mirrored = {
        ("plan", "--planner"): PlannerName,
        ("trajectory", "--yaw"): YawMode,
        ("sweep", "--backend"): SweepBackend,
    }
    found = {
        (command, option.opts[0]): option.type_descriptor.choices
        for command, option in options()
        if getattr(option.type_descriptor, "choices", None)
    }
    assert found == {key: get_args(literal) for key, literal in mirrored.items()}
    assert get_args(ReferenceName) == REFERENCE_NAMES
    by_name = {(command, option.opts[0]): option for command, option in options()}
    assert ", ".join(get_args(PlannerName)) in by_name["fly", "--path"].help
    assert ", ".join(REFERENCE_NAMES) in by_name["navigate", "--policy"].help


def test_no_command_copies_a_list_of_choices_into_an_enum():
    import importlib
    import pkgutil

    for info in pkgutil.iter_modules(cli.__path__):
        if info.name == "__main__":  # runs the command line on import
            continue
        module = importlib.import_module(f"uavnav.cli.{info.name}")
        enums = [
            name
            for name, value in vars(module).items()
            if inspect.isclass(value)
            and issubclass(value, enum.Enum)
            and value.__module__ == module.__name__
        ]
        assert enums == [], (info.name, enums)
