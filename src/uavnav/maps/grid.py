"""The map record: a boolean 3D occupancy grid with its metric frame, start and goal.

Axes are (row, col, altitude). A cell index ``(r, c, a)`` has its centre at metric coordinates
``origin + (index + 0.5) * cell_size`` with x along rows, y along columns and z along altitude
(metres). ``True`` in ``occupancy`` means an obstacle.

The ``.npz`` format is public:

- ``occupancy``: bool array of shape (R, C, A), required;
- ``start``, ``goal``: 3 integers each, required;
- ``cell_size``: one float, or three for rectangular cells (optional, default 1.0);
- ``origin``: 3 floats, metric position of the grid corner (optional, default 0).
"""

from __future__ import annotations

import math
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage

from uavnav.errors import MapError, UnreachableGoalError
from uavnav.io import atomic_path
from uavnav.maps.files import describe_bytes, error_detail, read_bytes

Cell = tuple[int, int, int]

#: Largest grid accepted, in cells. The learners keep per-cell tables (one-hot observations, the
#: greedy action of every free cell, visit counts), so memory grows with the cell count: the cap is
#: set so that a grid at the cap fits a machine of :data:`MEMORY_BUDGET_GIB`.
MAX_CELLS = 16_000_000
#: Memory (GiB) that a grid of :data:`MAX_CELLS` cells is budgeted to take while training.
MEMORY_BUDGET_GIB = 24
#: The budget per cell that follows (bytes, about 1.6 KiB).
BYTES_PER_CELL = MEMORY_BUDGET_GIB * 2**30 / MAX_CELLS

#: The six unit moves, in action order: +row, -row, +col, -col, +altitude, -altitude.
MOVES = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.int32
)
ACTION_NAMES = ("+row", "-row", "+col", "-col", "+alt", "-alt")


def real_array(value: object, name: str, expected: str) -> np.ndarray:
    """``value`` as an array of real numbers (integers or floats, not bools, strings, objects
    or complex numbers); anything else raises a :class:`MapError` that says ``expected``."""
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError, OverflowError):  # a ragged list, a mapping, ...
        raise MapError(f"{name} must be {expected}, got {value!r}") from None
    if arr.dtype.kind not in "iuf":
        kind = {"b": "booleans", "U": "strings", "S": "bytes", "O": "Python objects"}.get(
            arr.dtype.kind, f"dtype {arr.dtype}"
        )
        raise MapError(f"{name} must be {expected}, got {kind}: {value!r}")
    return arr


def _as_cell(value: object, name: str) -> Cell:
    expected = "3 integers (row, col, altitude)"
    arr = real_array(value, name, expected)
    if arr.shape != (3,):
        raise MapError(f"{name} must be {expected}, got {value!r}")
    if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
        raise MapError(f"{name} must be {expected}, got {value!r}")
    return (int(arr[0]), int(arr[1]), int(arr[2]))


def _as_cell_size(value: object) -> tuple[float, float, float]:
    expected = "one float or three (metres)"
    arr = np.atleast_1d(real_array(value, "cell_size", expected)).astype(float)
    if arr.shape == (1,):
        arr = np.repeat(arr, 3)
    if arr.shape != (3,):
        raise MapError(f"cell_size must be {expected}, got {value!r}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise MapError(f"cell_size must be positive and finite (metres), got {arr.tolist()}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _as_origin(value: object) -> tuple[float, float, float]:
    expected = "3 finite floats (metres)"
    arr = real_array(value, "origin", expected).astype(float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise MapError(f"origin must be {expected}, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def check_size(shape: tuple[int, ...], what: str = "grid") -> None:
    """Refuse a grid too large for memory before allocating it."""
    if len(shape) != 3 or any(int(s) < 1 for s in shape):
        raise MapError(
            f"{what} shape must be 3 positive sizes (rows, cols, altitudes), got {shape}"
        )
    cells = math.prod(int(s) for s in shape)
    if cells > MAX_CELLS:
        raise MapError(
            f"{what} of shape {tuple(int(s) for s in shape)} has {cells:,} cells, more than the "
            f"cap of {MAX_CELLS:,}: training keeps per-cell tables budgeted at "
            f"{MEMORY_BUDGET_GIB} GiB for {MAX_CELLS:,} cells ({BYTES_PER_CELL / 1024:.1f} KiB a "
            f"cell), so this grid would need about {cells * BYTES_PER_CELL / 2**30:,.1f} GiB; "
            "downsample it"
        )


#: Keys of the public ``.npz`` format, with what each must hold.
NPZ_KEYS = {
    "occupancy": "a bool array (rows, cols, altitudes)",
    "start": "3 integers (row, col, altitude)",
    "goal": "3 integers (row, col, altitude)",
    "cell_size": "one float or three (metres)",
    "origin": "3 floats (metres)",
}
NPZ_REQUIRED = ("occupancy", "start", "goal")


def read_npy_header(handle: object, where: str) -> tuple[tuple[int, ...], np.dtype]:
    """(shape, dtype) from the header of a ``.npy`` stream, which is left at the data."""
    try:
        version = np.lib.format.read_magic(handle)  # type: ignore[arg-type]
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(handle)  # type: ignore[arg-type]
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(handle)  # type: ignore[arg-type]
        else:
            raise MapError(f"{where} uses .npy format version {version}; expected 1.0 or 2.0")
    except MapError:
        raise
    except Exception as exc:  # numpy raises ValueError, EOFError, TypeError, SyntaxError...
        raise MapError(f"{where} has no valid .npy header: {' '.join(str(exc).split())}") from None
    if not isinstance(shape, tuple) or any(not isinstance(s, int) or s < 0 for s in shape):
        raise MapError(f"{where} declares an invalid shape {shape!r}")
    return shape, dtype


def dtype_name(dtype: np.dtype) -> str:
    """A dtype as a user reads it: ``bool``, ``float64``, ``Python objects``, ``strings``."""
    if dtype.hasobject:
        return "Python objects (dtype object)"
    if dtype.kind in "US":
        return f"strings (dtype {dtype})"
    return str(dtype)


def _npz_member(zf: zipfile.ZipFile, member: str, key: str, path: Path) -> np.ndarray:
    """One array of a ``.npz`` archive, checked from its header before the data is read."""
    where = f"map file {path}: key {key!r}"
    expected = NPZ_KEYS[key]
    try:
        with zf.open(member) as handle:
            shape, dtype = read_npy_header(handle, where)
            if key == "occupancy":
                if len(shape) != 3:
                    raise MapError(
                        f"{where} must be {expected}, got a {len(shape)}D array of shape {shape}"
                    )
                if dtype != np.bool_:
                    raise MapError(
                        f"{where} must be {expected} (True = obstacle), got {dtype_name(dtype)}"
                    )
                check_size(shape, where)
            else:
                if dtype.kind not in "iuf" or dtype.hasobject:
                    raise MapError(f"{where} must be {expected}, got {dtype_name(dtype)}")
                if math.prod(shape) > 3:
                    raise MapError(f"{where} must be {expected}, got an array of shape {shape}")
        with zf.open(member) as handle:  # read_array reads the header again
            return np.lib.format.read_array(handle, allow_pickle=False)
    except MapError:
        raise
    except Exception as exc:  # zipfile, zlib and numpy raise several types for corrupt data
        detail = error_detail(exc)
        raise MapError(f"{where} cannot be read (truncated or corrupt archive): {detail}") from None


@dataclass(frozen=True, eq=False)
class GridMap:
    """A validated 3D occupancy grid with start and goal cells.

    Construction checks everything (shape, dtype, start/goal inside and free, cell size); a goal
    that cannot be reached is only checked by :meth:`require_reachable`, since some tools (the
    map viewer) should still open such a map.
    """

    occupancy: np.ndarray
    """bool (R, C, A); True = obstacle."""
    start: Cell
    """Start cell (row, col, altitude)."""
    goal: Cell
    """Goal cell (row, col, altitude)."""
    cell_size: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Edge length of a cell along rows, cols, altitude (metres)."""
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Metric position of the grid's corner (metres)."""
    name: str = field(default="map")
    """Label used in figures and reports."""

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupancy)
        if occ.ndim != 3:
            raise MapError(
                f"occupancy must be a 3D array (rows, cols, altitudes), got {occ.ndim}D "
                f"shape {occ.shape}"
            )
        if occ.dtype != np.bool_:
            raise MapError(f"occupancy must be boolean (True = obstacle), got dtype {occ.dtype}")
        check_size(occ.shape, "occupancy")
        occ = np.ascontiguousarray(occ)
        occ.setflags(write=False)
        object.__setattr__(self, "occupancy", occ)
        object.__setattr__(self, "cell_size", _as_cell_size(self.cell_size))
        object.__setattr__(self, "origin", _as_origin(self.origin))
        for label in ("start", "goal"):
            cell = _as_cell(getattr(self, label), label)
            if not all(0 <= cell[i] < occ.shape[i] for i in range(3)):
                raise MapError(f"{label} {cell} is outside the grid of shape {occ.shape}")
            if occ[cell]:
                raise MapError(f"{label} {cell} is inside an obstacle")
            object.__setattr__(self, label, cell)
        if self.start == self.goal:
            raise MapError(f"start and goal are the same cell {self.start}")

    # -- derived values -------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(s) for s in self.occupancy.shape)  # type: ignore[return-value]

    @property
    def n_cells(self) -> int:
        return int(self.occupancy.size)

    @property
    def n_free(self) -> int:
        return int(self.occupancy.size - self.occupancy.sum())

    @property
    def density(self) -> float:
        """Fraction of cells that are obstacles."""
        return float(self.occupancy.mean())

    def in_grid(self, cells: np.ndarray) -> np.ndarray:
        """Which of ``cells`` (..., 3) lie inside the grid."""
        cells = np.asarray(cells)
        return np.all((cells >= 0) & (cells < np.array(self.shape)), axis=-1)

    def is_free(self, cells: np.ndarray) -> np.ndarray:
        """Which of ``cells`` (..., 3) are inside the grid and not obstacles."""
        cells = np.asarray(cells, dtype=np.int64)
        inside = self.in_grid(cells)
        clipped = np.clip(cells, 0, np.array(self.shape) - 1)
        return inside & ~self.occupancy[clipped[..., 0], clipped[..., 1], clipped[..., 2]]

    def to_metric(self, cells: np.ndarray) -> np.ndarray:
        """Cell indices (..., 3), integer or fractional, to metric positions (metres)."""
        return np.asarray(self.origin) + (np.asarray(cells, dtype=float) + 0.5) * np.asarray(
            self.cell_size
        )

    def to_cell(self, points: np.ndarray) -> np.ndarray:
        """Metric positions (..., 3) to the index of the cell that contains them."""
        rel = (np.asarray(points, dtype=float) - np.asarray(self.origin)) / np.asarray(
            self.cell_size
        )
        return np.floor(rel).astype(np.int64)

    def reachable(self) -> np.ndarray:
        """bool (R, C, A): free cells 6-connected to the start."""
        structure = ndimage.generate_binary_structure(3, 1)
        labels, _ = ndimage.label(~self.occupancy, structure=structure)
        return labels == labels[self.start]

    def require_reachable(self) -> None:
        """Raise :class:`UnreachableGoalError` when no 6-connected path joins start and goal."""
        if not self.reachable()[self.goal]:
            raise UnreachableGoalError(
                f"goal {self.goal} is unreachable from start {self.start}: A* (6-connected) "
                "found no path through the free cells"
            )

    def replace(self, **changes: object) -> GridMap:
        """A copy with some fields changed (validated again)."""
        fields = dict(
            occupancy=self.occupancy,
            start=self.start,
            goal=self.goal,
            cell_size=self.cell_size,
            origin=self.origin,
            name=self.name,
        )
        fields.update(changes)
        return GridMap(**fields)  # type: ignore[arg-type]

    # -- I/O ------------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the public ``.npz`` format atomically (temporary file, then rename)."""
        path = Path(path)
        with atomic_path(path) as tmp, open(tmp, "wb") as handle:
            np.savez_compressed(
                handle,
                occupancy=self.occupancy,
                start=np.array(self.start, dtype=np.int64),
                goal=np.array(self.goal, dtype=np.int64),
                cell_size=np.array(self.cell_size),
                origin=np.array(self.origin),
            )
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str], name: str | None = None) -> GridMap:
        """Read the public ``.npz`` format; every problem names the file and the key.

        Each array's header is checked (dtype, shape, size) before its data is read, so a
        huge, pickled or mistyped array is refused without being loaded."""
        path = Path(path)
        head = read_bytes(
            path, f"map file {path}", 64, what="a .npz file", expected="a .npz archive"
        )
        if head.startswith(b"\x93NUMPY"):
            raise MapError(
                f"map file {path} holds a single .npy array, not a .npz archive; rename it to "
                ".npy and give the start and goal cells"
            )
        if not head.startswith((b"PK\x03\x04", b"PK\x05\x06")):
            raise MapError(
                f"map file {path} is not a readable .npz archive (a zip of .npy arrays): "
                f"{describe_bytes(head)}"
            )
        try:
            zf = zipfile.ZipFile(path)
        except Exception as exc:  # BadZipFile, OSError, ValueError, EOFError...
            detail = error_detail(exc)
            raise MapError(
                f"map file {path} is a truncated or corrupt .npz archive: {detail}"
            ) from None
        with zf:
            members: dict[str, str] = {}
            for member in zf.namelist():
                members[member[:-4] if member.endswith(".npy") else member] = member
            missing = [k for k in NPZ_REQUIRED if k not in members]
            if missing:
                raise MapError(
                    f"map file {path} lacks key(s) {missing}; expected occupancy (bool R×C×A), "
                    "start (3 ints), goal (3 ints), optional cell_size and origin"
                )
            unknown = sorted(set(members) - set(NPZ_KEYS))
            if unknown or any(not members[k].endswith(".npy") for k in members):
                bad = unknown or [m for m in members.values() if not m.endswith(".npy")]
                raise MapError(
                    f"map file {path} has unknown key(s) {bad}; allowed: occupancy, start, "
                    "goal, cell_size, origin"
                )
            kwargs: dict[str, object] = {
                key: _npz_member(zf, members[key], key, path) for key in NPZ_KEYS if key in members
            }
        try:
            return cls(**kwargs, name=name or path.stem)  # type: ignore[arg-type]
        except MapError as exc:
            raise MapError(f"map file {path}: {exc}") from exc

    def describe(self) -> dict[str, object]:
        """Summary used by ``uavnav map check`` and run reports."""
        return {
            "name": self.name,
            "shape": list(self.shape),
            "cells": self.n_cells,
            "free_cells": self.n_free,
            "density": round(self.density, 4),
            "start": list(self.start),
            "goal": list(self.goal),
            "cell_size": list(self.cell_size),
            "origin": list(self.origin),
        }
