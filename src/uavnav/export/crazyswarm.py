"""Crazyswarm polynomial trajectory CSV: the file ``uav_trajectory.Trajectory.loadcsv`` reads.

One row per segment, 33 columns: ``duration,x^0..x^7,y^0..y^7,z^0..z^7,yaw^0..yaw^7``, with each
axis's coefficients in ascending powers of the segment's local time (seconds), exactly as
:class:`~uavnav.trajectory.polynomial.PiecewisePolynomial` stores them. The Crazyflie firmware
evaluates pieces of degree 7 at most, so lower degrees are zero-padded and higher ones refused.
Positions are metres in the world frame, yaw radians.

The firmware also holds at most :data:`MAX_PIECES` pieces in its trajectory memory: a longer
trajectory is refused by :func:`write_crazyswarm_csv` (naming its piece count), and
:func:`write_crazyswarm_parts` splits it into consecutive files of at most that many pieces, each
to be uploaded and started after the previous one ends.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from uavnav.errors import ExportError
from uavnav.io import write_text
from uavnav.trajectory.polynomial import PiecewisePolynomial

#: Highest degree a Crazyswarm piece holds (8 coefficients per axis).
MAX_DEGREE = 7

#: Pieces one uploaded trajectory may have. Source: crazyflie-firmware,
#: src/modules/interface/crtp_commander_high_level.h: ``TRAJECTORY_MEMORY_SIZE 4096`` ("4k allows us
#: to store 31 poly4d pieces"); a ``struct poly4d`` (pptraj.h) is 4 × 8 float coefficients and a
#: float duration, 132 bytes, and 4096 // 132 = 31. The memory is shared by all uploaded
#: trajectories of one Crazyflie.
MAX_PIECES = 31

HEADER = ",".join(
    ["duration"] + [f"{axis}^{j}" for axis in ("x", "y", "z", "yaw") for j in range(MAX_DEGREE + 1)]
)


def crazyswarm_rows(
    position: PiecewisePolynomial, yaw: PiecewisePolynomial | None = None
) -> np.ndarray:
    """(S, 33) rows; ``yaw`` (dim 1) must share the position's durations, zero when omitted."""
    _check_piece(position, "position", 3, " (order r ≤ 4 fits)")
    pos = position.with_degree(MAX_DEGREE).coefficients  # (S, 8, 3)
    yaw_coeffs = np.zeros((position.n_segments, MAX_DEGREE + 1))
    if yaw is not None:
        _check_piece(yaw, "yaw", 1)
        if yaw.n_segments != position.n_segments or not np.allclose(
            yaw.durations, position.durations, rtol=1e-12, atol=0
        ):
            raise ExportError(
                f"yaw has {yaw.n_segments} segments / durations that differ from the position's "
                f"{position.n_segments}; Crazyswarm stores one duration per row"
            )
        yaw_coeffs = yaw.with_degree(MAX_DEGREE).coefficients[:, :, 0]
    return np.column_stack(
        [position.durations, pos[:, :, 0], pos[:, :, 1], pos[:, :, 2], yaw_coeffs]
    )


def _check_piece(poly: PiecewisePolynomial, name: str, dim: int, hint: str = "") -> None:
    """A polynomial Crazyswarm's rows can hold: ``dim`` axes, degree ≤ MAX_DEGREE."""
    if poly.dim != dim:
        raise ExportError(f"Crazyswarm needs a {name} polynomial of dim {dim}, got dim {poly.dim}")
    if poly.degree > MAX_DEGREE:
        raise ExportError(
            f"Crazyswarm pieces hold degree ≤ {MAX_DEGREE} ({MAX_DEGREE + 1} coefficients per "
            f"axis); the {name} polynomial has degree {poly.degree}{hint}"
        )


def _write_rows(path: str | os.PathLike[str], rows: np.ndarray) -> Path:
    buffer = io.StringIO()
    np.savetxt(buffer, rows, delimiter=",", fmt="%.17g", header=HEADER, comments="")
    return write_text(path, buffer.getvalue())


def write_crazyswarm_csv(
    path: str | os.PathLike[str],
    position: PiecewisePolynomial,
    yaw: PiecewisePolynomial | None = None,
) -> Path:
    """Write the 33-column CSV atomically (full double precision); returns the path. More than
    :data:`MAX_PIECES` segments is refused (use :func:`write_crazyswarm_parts`)."""
    rows = crazyswarm_rows(position, yaw)
    if len(rows) > MAX_PIECES:
        raise ExportError(
            f"the trajectory has {len(rows)} pieces; a Crazyflie holds at most {MAX_PIECES} "
            f"in its trajectory memory: split it into {-(-len(rows) // MAX_PIECES)} files "
            "(write_crazyswarm_parts) or fly fewer waypoints"
        )
    return _write_rows(path, rows)


def write_crazyswarm_parts(
    path: str | os.PathLike[str],
    position: PiecewisePolynomial,
    yaw: PiecewisePolynomial | None = None,
    max_pieces: int = MAX_PIECES,
) -> list[Path]:
    """``path`` itself when the trajectory fits in ``max_pieces`` pieces, else consecutive files
    ``<stem>_part1.csv``, ``<stem>_part2.csv`` … of at most ``max_pieces`` pieces each (every
    piece is in its own local time, so a part starts where the previous one ended)."""
    if int(max_pieces) != max_pieces or not 1 <= max_pieces <= MAX_PIECES:
        raise ExportError(f"max_pieces must be an integer in [1, {MAX_PIECES}], got {max_pieces}")
    rows = crazyswarm_rows(position, yaw)
    path = Path(path)
    if len(rows) <= max_pieces:
        return [_write_rows(path, rows)]
    parts = range(0, len(rows), int(max_pieces))
    return [
        _write_rows(
            path.with_name(f"{path.stem}_part{i + 1}{path.suffix}"), rows[s : s + max_pieces]
        )
        for i, s in enumerate(parts)
    ]


def read_crazyswarm_csv(
    path: str | os.PathLike[str],
) -> tuple[PiecewisePolynomial, PiecewisePolynomial]:
    """Position and yaw polynomials back from a Crazyswarm CSV (skipping its header line)."""
    path = Path(path)
    if not path.is_file():
        raise ExportError(f"Crazyswarm CSV {path} does not exist")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise ExportError(f"Crazyswarm CSV {path} is not numeric CSV: {exc}") from exc
    if data.shape[1] != 1 + 4 * (MAX_DEGREE + 1):
        raise ExportError(f"Crazyswarm CSV {path} has {data.shape[1]} columns, expected 33")
    k = MAX_DEGREE + 1
    coeffs = np.stack(
        [data[:, 1 : 1 + k], data[:, 1 + k : 1 + 2 * k], data[:, 1 + 2 * k : 1 + 3 * k]], axis=2
    )
    yaw = data[:, 1 + 3 * k :, None]
    return PiecewisePolynomial(coeffs, data[:, 0]), PiecewisePolynomial(yaw, data[:, 0])
