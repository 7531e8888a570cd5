"""Waypoint files for ``uavnav trajectory``: x,y,z metres as CSV or JSON.

- **CSV**: one waypoint per line, ``x,y,z`` in metres; an optional header line (``x,y,z``, any
  line whose fields are not numbers), blank lines and ``#`` comments are skipped.
- **JSON**: a list of ``[x, y, z]`` rows; an object with a ``waypoints_m`` (or ``waypoints``) list;
  or a ``flight.json`` record list, whose first record's ``waypoints_m`` is read.

Every problem raises :class:`~uavnav.errors.TrajectoryError` naming the file, the line or row and
what was expected. Coordinates must be finite and within :data:`MAX_COORDINATE_M` of the origin
(a local metric frame), and a file holds from 2 to :data:`MAX_WAYPOINTS` waypoints: the solver
and the samplers allocate arrays that grow with the distances and the count.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from uavnav.config.user_files import read_text
from uavnav.errors import TrajectoryError

#: Largest |x|, |y| or |z| accepted (metres): 1000 km, a local frame around the export origin.
MAX_COORDINATE_M = 1e6
#: Most waypoints one file may hold.
MAX_WAYPOINTS = 100_000
#: Largest waypoints file read (bytes).
MAX_FILE_BYTES = 64 * 2**20

AXES = ("x", "y", "z")


def _read_text(path: Path) -> str:
    return read_text(
        path,
        f"waypoints file {path}",
        TrajectoryError,
        max_bytes=MAX_FILE_BYTES,
        expected="x,y,z CSV or JSON",
    )


def _coordinate(value: float, axis: str, where: str) -> float:
    if not math.isfinite(value):
        raise TrajectoryError(f"{where}: {axis} = {value} is not a finite number of metres")
    if abs(value) > MAX_COORDINATE_M:
        raise TrajectoryError(
            f"{where}: {axis} = {value:g} m is farther than {MAX_COORDINATE_M:g} m from the "
            "origin (MAX_COORDINATE_M); use a local frame"
        )
    return value


def _count(points: list[list[float]], path: Path) -> np.ndarray:
    if len(points) < 2:
        raise TrajectoryError(
            f"waypoints file {path} must hold rows of x,y,z metres, at least 2 of them; "
            f"got {len(points)}"
        )
    return np.array(points, dtype=float).reshape(len(points), 3)


def _parse_csv(text: str, path: Path) -> np.ndarray:
    points: list[list[float]] = []
    first = True
    for number, line in enumerate(text.splitlines(), start=1):
        content = line.split("#", 1)[0].strip()
        if not content:
            continue
        fields = [f.strip() for f in content.split(",")]
        where = f"waypoints file {path} line {number}"
        values: list[float] = []
        for i, field in enumerate(fields):
            try:
                values.append(float(field))
            except ValueError:
                if first and all(not _is_number(f) for f in fields):
                    break  # a header line such as x,y,z
                raise TrajectoryError(
                    f"{where}: field {i + 1} {field!r} is not a number; expected rows of x,y,z "
                    "metres"
                ) from None
        else:
            if len(fields) != 3:
                raise TrajectoryError(
                    f"{where}: expected rows of x,y,z metres (3 numbers), got {len(fields)} "
                    f"field(s) {content!r}"
                )
            points.append([_coordinate(v, a, where) for v, a in zip(values, AXES, strict=True)])
            if len(points) > MAX_WAYPOINTS:
                raise TrajectoryError(
                    f"waypoints file {path} holds more than {MAX_WAYPOINTS:,} waypoints"
                )
        first = False
    return _count(points, path)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _json_rows(data: Any, path: Path) -> list[Any]:
    """The list of rows inside a JSON document (a list, an object or flight.json records)."""
    where = f"waypoints file {path}"
    if isinstance(data, list) and data and isinstance(data[0], dict):
        if "waypoints_m" not in data[0]:
            raise TrajectoryError(
                f"{where}: record 0 (a flight.json record?) has no 'waypoints_m' list; its keys "
                f"are {sorted(data[0])[:10]}"
            )
        data = data[0]["waypoints_m"]
        where = f"{where} record 0 'waypoints_m'"
    elif isinstance(data, dict):
        key = "waypoints_m" if "waypoints_m" in data else "waypoints"
        if key not in data:
            raise TrajectoryError(
                f"{where} holds an object without a 'waypoints_m' or 'waypoints' list; its keys "
                f"are {sorted(data)[:10]}"
            )
        data = data[key]
        where = f"{where} key {key!r}"
    if not isinstance(data, list):
        raise TrajectoryError(
            f"{where} must be a list of rows of x,y,z metres, got {type(data).__name__}"
        )
    return data


def _parse_json(text: str, path: Path) -> np.ndarray:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise TrajectoryError(
            f"waypoints file {path} is not valid JSON: line {exc.lineno}, column {exc.colno}: "
            f"{exc.msg}"
        ) from None
    except RecursionError:
        raise TrajectoryError(f"waypoints file {path} is JSON nested too deeply") from None
    except ValueError as exc:  # e.g. an integer literal of more than 4300 digits
        raise TrajectoryError(
            f"waypoints file {path} is not valid JSON: {' '.join(str(exc).split())}"
        ) from None
    rows = _json_rows(data, path)
    if len(rows) > MAX_WAYPOINTS:
        raise TrajectoryError(
            f"waypoints file {path} holds {len(rows):,} waypoints, more than {MAX_WAYPOINTS:,}"
        )
    points = []
    for i, row in enumerate(rows):
        where = f"waypoints file {path} row {i}"
        if (
            not isinstance(row, list)
            or len(row) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in row)
        ):
            shown = json.dumps(row)
            shown = shown if len(shown) <= 60 else shown[:57] + "..."
            raise TrajectoryError(f"{where} must be [x, y, z] (3 numbers, metres), got {shown}")
        values = []
        for v, axis in zip(row, AXES, strict=True):
            try:
                values.append(_coordinate(float(v), axis, where))
            except OverflowError:  # an integer with hundreds of digits
                raise TrajectoryError(
                    f"{where}: {axis} is an integer too large for a float, farther than "
                    f"{MAX_COORDINATE_M:g} m from the origin (MAX_COORDINATE_M)"
                ) from None
        points.append(values)
    return _count(points, path)


def read_waypoints(path: str | os.PathLike[str]) -> np.ndarray:
    """(N, 3) metres, N ≥ 2, from a CSV (x,y,z per row, optional header) or JSON file (a list of
    rows, an object with ``waypoints_m``/``waypoints``, or flight.json records)."""
    path = Path(path)
    text = _read_text(path)
    if path.suffix.lower() == ".json":
        return _parse_json(text, path)
    return _parse_csv(text, path)
