"""Reading the files a user hands in: UTF-8 text and strict YAML, every problem one line.

Config files, map specs, image sidecars and waypoint files all come through here, so a missing
file, a folder, undecodable bytes, bad YAML, a repeated key or a key that is not a string is
refused the same way everywhere: one error (``ConfigError`` unless the caller names another)
that starts with what the file is and says where in it the problem lies.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from uavnav.errors import ConfigError, UavnavError, error_detail


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, except that a mapping may not repeat a key (PyYAML keeps the last)
    and a bad date names its line instead of escaping as a bare ValueError."""

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, yaml.Mark] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue  # ``<<: *base`` may be overridden by the keys beside it
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping",
                        node.start_mark,
                        f"found an unhashable key {key!r}",
                        key_node.start_mark,
                    ) from None
                if first is not None:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping",
                        node.start_mark,
                        f"duplicate key {key!r} (first given on line {first.line + 1})",
                        key_node.start_mark,
                    )
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)  # type: ignore[arg-type]

    def construct_yaml_timestamp(self, node: yaml.Node) -> Any:
        try:
            return super().construct_yaml_timestamp(node)  # type: ignore[arg-type]
        except (ValueError, OverflowError) as exc:
            raise yaml.constructor.ConstructorError(
                None, None, f"bad date {node.value!r}: {exc}", node.start_mark
            ) from None


_UniqueKeyLoader.add_constructor(
    "tag:yaml.org,2002:timestamp", _UniqueKeyLoader.construct_yaml_timestamp
)


def yaml_problem(exc: BaseException) -> str:
    """One line: where in the text and what is wrong (PyYAML's messages span several lines)."""
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        problem = exc.problem or exc.context or "invalid YAML"
        if exc.context and exc.problem and not exc.context.startswith("while constructing"):
            problem = f"{problem} ({exc.context})"
        if mark is not None:
            return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
        return str(problem)
    if isinstance(exc, yaml.reader.ReaderError):
        char = exc.character if isinstance(exc.character, int) else ord(exc.character)
        return f"character {exc.position}: {exc.reason} (#x{char:04x})"
    if isinstance(exc, RecursionError):
        return "it is nested too deeply"
    return error_detail(exc)


def safe_load_unique(text: str, where: str, error: type[UavnavError] = ConfigError) -> Any:
    """``yaml.safe_load`` that refuses a repeated key; any problem raises ``error`` whose
    message starts with ``where`` (e.g. ``"config file run.yaml"``) and names the line."""
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass
    except Exception as exc:  # PyYAML and the constructors it calls raise several types
        raise error(f"{where} is not valid YAML: {yaml_problem(exc)}") from None


def read_text(
    path: str | Path,
    where: str,
    error: type[UavnavError] = ConfigError,
    *,
    max_bytes: int | None = None,
    expected: str = "",
) -> str:
    """The UTF-8 text of a file; a missing file, a folder, a file over ``max_bytes`` or other
    bytes raise ``error`` (``expected`` names what the file should hold)."""
    path = Path(path)
    if os.path.isdir(path):
        raise error(f"{where} is a folder, not a file")
    if not os.path.isfile(path):
        raise error(f"{where} does not exist")
    try:
        size = path.stat().st_size
        if max_bytes is not None and size > max_bytes:
            raise error(f"{where} is {size:,} bytes, more than the {max_bytes:,} it may have")
        raw = path.read_bytes()
    except OSError as exc:
        raise error(f"{where} cannot be read: {exc.strerror or exc}") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        hint = f"; expected {expected}" if expected else ""
        raise error(
            f"{where} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}){hint}"
        ) from None


def _string_keys(data: Any, where: str, at: str = "") -> None:
    """Refuse a mapping key that is not a string (``yes:`` or ``1:`` in a config file)."""
    if isinstance(data, dict):
        for key, value in data.items():
            if not isinstance(key, str):
                inside = f" inside {at!r}" if at else ""
                raise ConfigError(
                    f"{where}: key {key!r}{inside} must be a string (quote it), "
                    f"got {type(key).__name__}"
                )
            _string_keys(value, where, f"{at}.{key}" if at else key)
    elif isinstance(data, list):
        for i, value in enumerate(data):
            _string_keys(value, where, f"{at}[{i}]")


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping; problems (missing file, not UTF-8, bad YAML, a repeated key, a
    key that is not a string, no mapping at the top) raise :class:`ConfigError` naming the
    file."""
    path = Path(path)
    where = f"config file {path}"
    data = safe_load_unique(read_text(path, where), where) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where} must hold a mapping at the top level")
    _string_keys(data, where)
    return data
