"""The public ``.npz`` map format, read and written for :class:`~uavnav.maps.grid.GridMap`:

- ``occupancy``: bool array of shape (R, C, A), required;
- ``start``, ``goal``: 3 integers each, required;
- ``cell_size``: one float, or three for rectangular cells (optional, default 1.0);
- ``origin``: 3 floats, metric position of the grid corner (optional, default 0).

Reading checks every array's header (dtype, shape, size) before its data, so a huge, pickled or
mistyped array is refused without being loaded; the values themselves are checked by the record.
"""

from __future__ import annotations

import math
import os
import zipfile
from pathlib import Path

import numpy as np

from uavnav.errors import MapError, error_detail
from uavnav.io import atomic_path
from uavnav.maps.checks import check_size
from uavnav.maps.files import describe_bytes, read_bytes
from uavnav.maps.npy_format import dtype_name, read_npy_header

#: Keys of the public ``.npz`` format, with what each must hold.
NPZ_KEYS = {
    "occupancy": "a bool array (rows, cols, altitudes)",
    "start": "3 integers (row, col, altitude)",
    "goal": "3 integers (row, col, altitude)",
    "cell_size": "one float or three (metres)",
    "origin": "3 floats (metres)",
}
NPZ_REQUIRED = ("occupancy", "start", "goal")


def _read_member(zf: zipfile.ZipFile, member: str, key: str, path: Path) -> np.ndarray:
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


def read_npz(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a ``.npz`` map by key, each checked from its header; every problem names
    the file and the key."""
    head = read_bytes(path, f"map file {path}", 64, what="a .npz file", expected="a .npz archive")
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
        arrays: dict[str, np.ndarray] = {
            key: _read_member(zf, members[key], key, path) for key in NPZ_KEYS if key in members
        }
    return arrays


def write_npz(
    path: str | os.PathLike[str],
    occupancy: np.ndarray,
    start: tuple[int, int, int],
    goal: tuple[int, int, int],
    cell_size: tuple[float, float, float],
    origin: tuple[float, float, float],
) -> Path:
    """Write a map in the public format atomically (temporary file, then rename), so that a
    reader never sees half a file."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        np.savez_compressed(
            handle,
            occupancy=occupancy,
            start=np.array(start, dtype=np.int64),
            goal=np.array(goal, dtype=np.int64),
            cell_size=np.array(cell_size),
            origin=np.array(origin),
        )
    return path
