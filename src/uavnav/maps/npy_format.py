"""``.npy`` files: the header check that the ``.npz`` map reader and the ``.npy`` voxel-array
reader share, and the voxel-array reader itself.

A ``.npy`` array's shape and dtype are read from its header before any data, so a huge, pickled
or mistyped array is refused without being loaded.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from uavnav.errors import MapError, error_detail
from uavnav.maps.checks import check_size
from uavnav.maps.files import describe_bytes, read_bytes

#: dtype kinds a ``.npy`` voxel array may have: bool, or signed/unsigned integers holding 0/1.
NPY_KINDS = "biu"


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
        raise MapError(f"{where} has no valid .npy header: {error_detail(exc)}") from None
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


def load_npy(path: str | Path) -> np.ndarray:
    """A ``.npy`` voxel array as bool (R, C, A); shape, dtype and size are checked from the
    header before any data is read."""
    path = Path(path)
    where = f"voxel file {path}"
    head = read_bytes(path, where, 64, what="a .npy file", expected="a .npy array")
    if head.startswith((b"PK\x03\x04", b"PK\x05\x06")):
        raise MapError(
            f"{where} is a zip archive (a .npz map?), not a .npy array; rename it to .npz"
        )
    if not head.startswith(b"\x93NUMPY"):
        raise MapError(f"{where} is not a .npy array: {describe_bytes(head)}")
    try:
        with open(path, "rb") as handle:
            shape, dtype = read_npy_header(handle, where)
            if len(shape) != 3:
                raise MapError(
                    f"{where} holds a {len(shape)}D array of shape {shape}; expected "
                    "3D (rows, cols, altitudes)"
                )
            if dtype.kind not in NPY_KINDS or dtype.hasobject:
                raise MapError(
                    f"{where} has dtype {dtype_name(dtype)}; expected bool or 0/1 integers"
                )
            check_size(shape, where)
            need = math.prod(shape) * dtype.itemsize
            have = path.stat().st_size - handle.tell()
            if have < need:
                raise MapError(
                    f"{where} is truncated: its header declares {need:,} bytes of data for shape "
                    f"{shape}, but only {have:,} follow"
                )
            handle.seek(0)
            arr = np.lib.format.read_array(handle, allow_pickle=False)
    except MapError:
        raise
    except Exception as exc:  # OSError, or numpy's ValueError for a corrupt file
        raise MapError(f"{where} cannot be read: {error_detail(exc)}") from None
    if arr.dtype == np.bool_:
        return arr
    bad = (arr != 0) & (arr != 1)
    if bad.any():
        cell = tuple(int(v) for v in np.argwhere(bad)[0])
        raise MapError(f"{where} has value {arr[cell]} at cell {cell}; expected only 0 and 1")
    return arr.astype(bool)
