"""What every file-kind module shares: a missing or unreadable JSON file refused, naming it.

Each file kind checks what its JSON holds itself (:mod:`uavnav.records.eval_file` …); this is
the part before that, and the cell-list check several of them make.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from uavnav.errors import RunFolderError

T = TypeVar("T")


def require_file(path: Path, what: str) -> Path:
    """``path`` if it exists; else a RunFolderError saying the folder is not a finished run."""
    if not path.exists():
        raise RunFolderError(
            f"{path} is missing: {path.parent if what != 'folder' else path} is not a finished "
            f"`uavnav compare` run ({what} expected, see docs/run-folder.md)"
        )
    return path


def read_json(path: Path, what: str) -> Any:
    """The JSON in ``path``; missing, unreadable or not JSON → RunFolderError naming ``what``."""
    require_file(path, what)
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunFolderError(f"{path} is not valid JSON ({what}): {exc}") from exc


def parse_whole(path: Path, parse: Callable[[], T]) -> T:
    """``parse()``, with any shape a record should not have (a number where a list belongs, a
    missing key deeper down) refused as a RunFolderError naming the file."""
    try:
        return parse()
    except RunFolderError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise RunFolderError(
            f"{path} is truncated or corrupt (see docs/run-folder.md): {exc!r}"
        ) from exc


def cells_array(value: Any, where: str, *, allow_empty: bool = False) -> np.ndarray:
    """``value`` as an (n, 3) float array of cells or points; anything else → RunFolderError."""
    arr = np.asarray(value, dtype=float)
    if arr.size == 0 and allow_empty:
        return arr.reshape(0, 3)
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) == 0:
        raise RunFolderError(f"{where} must be a non-empty list of [x, y, z] triples")
    return arr
