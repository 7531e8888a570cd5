"""The file checks every map reader shares, so that each problem reads the same whatever the
format: a folder, a missing, unreadable or empty file, binary bytes where text was expected, a
YAML file that is not a mapping of string keys.

Every check raises a :class:`~uavnav.errors.MapError` whose message starts with ``where`` (e.g.
``"PLY file scan.ply"``), the reader's name for the file.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from uavnav.config.user_files import read_text, safe_load_unique
from uavnav.errors import MapError


def describe_bytes(head: bytes) -> str:
    """How the first bytes of a file that should be binary look, for an error message."""
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError as exc:  # a character cut at the end of ``head`` is fine
        text = head[: exc.start].decode("utf-8") if exc.start >= len(head) - 3 else ""
    if text and all(c.isprintable() or c in "\t\r\n" for c in text):
        return f"it is a text file starting {text[:40]!r}"
    return f"it starts with bytes {head[:16]!r}"


def _refuse_non_file(path: str | os.PathLike[str], where: str, what: str) -> None:
    if os.path.isdir(path):
        raise MapError(f"{where} is a folder, not {what}")
    if not os.path.isfile(path):
        raise MapError(f"{where} does not exist")


def check_file(path: str | os.PathLike[str], where: str, what: str = "a file") -> None:
    """Refuse a folder, a missing or an empty file before a library (Pillow, laspy) opens it,
    so that its own, vaguer error never reaches the user; ``what`` is what a folder is not."""
    _refuse_non_file(path, where, what)
    if os.stat(path).st_size == 0:
        raise MapError(f"{where} is empty (0 bytes)")


def read_bytes(
    path: str | os.PathLike[str],
    where: str,
    limit: int | None = None,
    *,
    what: str = "a file",
    expected: str = "",
) -> bytes:
    """The bytes of a map file, only its first ``limit`` when given (a header), or a MapError
    naming ``where``: a folder (not ``what``), a missing, unreadable or empty file (``expected``
    says what it should have held)."""
    _refuse_non_file(path, where, what)
    try:
        with open(path, "rb") as handle:
            head = handle.read(limit)
    except OSError as exc:
        raise MapError(f"{where} cannot be read: {exc.strerror or exc}") from None
    if not head:
        raise MapError(
            f"{where} is empty (0 bytes)" + (f"; expected {expected}" if expected else "")
        )
    return head


def read_yaml_mapping(path: str | Path, where: str, holds: str) -> dict[str, Any]:
    """A YAML file's mapping (repeated keys refused), each key a string; anything else raises a
    MapError saying that ``where`` must hold ``holds``."""
    data = safe_load_unique(read_text(path, where, MapError), where, MapError)
    if not isinstance(data, dict):
        raise MapError(f"{where} must hold {holds}")
    keys = [k for k in data if not isinstance(k, str)]
    if keys:
        raise MapError(f"{where}: key {keys[0]!r} must be a string (quote it)")
    return data
