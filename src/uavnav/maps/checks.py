"""The checks a map's values pass before a grid is built from them: real-number arrays, cells,
cell sizes, origins, the largest grid that fits memory, and the numbers the readers' options
hold (fractions of white, altitude counts).

They sit apart from the record (:mod:`uavnav.maps.grid`) because every source checks the same
values before it has a grid: the ``.npz`` and ``.npy`` readers check sizes from a file's header,
the image readers before decoding a pixel, a map spec its start, goal, cell size and origin.
"""

from __future__ import annotations

import math

import numpy as np

from uavnav.errors import MapError

#: Largest grid accepted, in cells. The learners keep per-cell tables (one-hot observations, the
#: greedy action of every free cell, visit counts), so memory grows with the cell count: the cap is
#: set so that a grid at the cap fits a machine of :data:`MEMORY_BUDGET_GIB`.
MAX_CELLS = 16_000_000
#: Memory (GiB) that a grid of :data:`MAX_CELLS` cells is budgeted to take while training.
MEMORY_BUDGET_GIB = 24
#: The budget per cell that follows (bytes, about 1.6 KiB).
BYTES_PER_CELL = MEMORY_BUDGET_GIB * 2**30 / MAX_CELLS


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


def as_cell(
    value: object, name: str, expected: str = "3 integers (row, col, altitude)"
) -> tuple[int, int, int]:
    """``value`` as a cell index, 3 integers (integral floats too); ``expected`` says so in the
    error (a YAML spec writes it as a list)."""
    arr = real_array(value, name, expected)
    if arr.shape != (3,):
        raise MapError(f"{name} must be {expected}, got {value!r}")
    if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
        raise MapError(f"{name} must be {expected}, got {value!r}")
    return (int(arr[0]), int(arr[1]), int(arr[2]))


def as_cell_size(value: object) -> tuple[float, float, float]:
    """``value`` as a cell's three edges (metres): one positive number for cubes, or three."""
    expected = "one float or three (metres)"
    arr = np.atleast_1d(real_array(value, "cell_size", expected)).astype(float)
    if arr.shape == (1,):
        arr = np.repeat(arr, 3)
    if arr.shape != (3,):
        raise MapError(f"cell_size must be {expected}, got {value!r}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise MapError(f"cell_size must be positive and finite (metres), got {arr.tolist()}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def as_origin(value: object) -> tuple[float, float, float]:
    """``value`` as the metric position of a grid's corner, three finite numbers (metres)."""
    expected = "3 finite floats (metres)"
    arr = real_array(value, "origin", expected).astype(float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise MapError(f"origin must be {expected}, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _count(n: int, grouped: bool = True) -> str:
    """An integer for a message (thousands separated when ``grouped``), or its power of ten
    when it is absurd."""
    if n >= 10**15:
        return f"~10^{len(str(n)) - 1}"
    return f"{n:,}" if grouped else str(n)


def check_size(shape: tuple[int, ...], what: str = "grid") -> None:
    """Refuse a grid too large for memory before allocating it."""
    if len(shape) != 3 or any(int(s) < 1 for s in shape):
        raise MapError(
            f"{what} shape must be 3 positive sizes (rows, cols, altitudes), got {shape}"
        )
    cells = math.prod(int(s) for s in shape)
    if cells > MAX_CELLS:
        # Exact while a float holds it; an absurd shape (a cell size of 1e-300 m) says 10^N.
        gib = (
            f"{cells * BYTES_PER_CELL / 2**30:,.1f}"
            if cells < 10**200
            else _count(cells * int(BYTES_PER_CELL) // 2**30)
        )
        sizes = ", ".join(_count(int(s), grouped=False) for s in shape)
        raise MapError(
            f"{what} of shape ({sizes}) has {_count(cells)} cells, more than the "
            f"cap of {MAX_CELLS:,}: training keeps per-cell tables budgeted at "
            f"{MEMORY_BUDGET_GIB} GiB for {MAX_CELLS:,} cells ({BYTES_PER_CELL / 1024:.1f} KiB a "
            f"cell), so this grid would need about {gib} GiB; "
            "downsample it"
        )


def is_finite(value: float) -> bool:
    """math.isfinite that calls an int too large for a float infinite instead of raising."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def as_fraction(value: float, name: str, where: str) -> float:
    """``value`` as a number in [0, 1] (an intensity threshold), or a MapError naming ``where``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MapError(f"{where}: {name} must be a number in [0, 1], got {value!r}")
    if not (is_finite(value) and 0.0 <= value <= 1.0):
        raise MapError(f"{where}: {name} must be in [0, 1], got {value}")
    return float(value)


def check_altitudes(altitudes: int, where: str) -> None:
    """Refuse an altitude count (a grid's third size) that is not an integer ≥ 1."""
    if isinstance(altitudes, bool) or int(altitudes) != altitudes:
        raise MapError(f"{where}: altitudes must be an integer ≥ 1, got {altitudes!r}")
    if altitudes < 1:
        raise MapError(f"{where}: altitudes must be an integer ≥ 1, got {altitudes}")
