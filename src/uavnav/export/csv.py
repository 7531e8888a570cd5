"""Sampled trajectory CSV: one row per time step with position, velocity, acceleration, jerk, yaw.

Header ``t,x,y,z,vx,vy,vz,ax,ay,az,jx,jy,jz,yaw``; seconds, metres and radians in the world frame
of :class:`~uavnav.trajectory.flat.FlatOutput`. Rows run from t = 0 every ``1/rate_hz`` seconds,
and the last row is always the end time.
"""

from __future__ import annotations

import io
import math
import os
from pathlib import Path

import numpy as np

from uavnav.errors import ExportError
from uavnav.io import write_text
from uavnav.trajectory.flat import Reference

#: Most rows one sampled CSV may hold (10 million rows of 14 numbers, about 2 GB of text): a
#: rate or a duration past it is a slip, refused before any sampling.
MAX_SAMPLES = 10_000_000

COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "jx", "jy", "jz", "yaw")


def sample_times(duration: float, rate_hz: float) -> np.ndarray:
    """0, 1/rate, 2/rate, … and the end time itself (no duplicate when it falls on the grid)."""
    rate_hz = float(rate_hz)
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ExportError(
            f"rate_hz must be positive and finite (samples per second), got {rate_hz}"
        )
    if not (math.isfinite(duration) and duration >= 0):
        raise ExportError(f"trajectory duration must be finite and ≥ 0 s, got {duration}")
    if duration * rate_hz + 1 > MAX_SAMPLES:
        raise ExportError(
            f"sampling {duration:.6g} s at {rate_hz:.6g} Hz gives {duration * rate_hz:.3g} rows, "
            f"more than {MAX_SAMPLES:,}; lower --rate to at most "
            f"{(MAX_SAMPLES - 1) / max(duration, 1e-9):.6g} Hz"
        )
    n = math.floor(duration * rate_hz + 1e-9)
    t = np.arange(n + 1) / rate_hz
    if duration - t[-1] > 1e-9:
        t = np.append(t, duration)
    return t


def trajectory_table(reference: Reference, rate_hz: float) -> np.ndarray:
    """(n, 14) samples in the order of :data:`COLUMNS`."""
    t = sample_times(float(reference.duration), rate_hz)
    f = reference.flat(t)
    return np.column_stack([t, f.position, f.velocity, f.acceleration, f.jerk, f.yaw])


def write_trajectory_csv(
    reference: Reference, path: str | os.PathLike[str], rate_hz: float = 100.0
) -> Path:
    """Write the sampled CSV atomically; returns the path."""
    table = trajectory_table(reference, rate_hz)
    buffer = io.StringIO()
    np.savetxt(buffer, table, delimiter=",", fmt="%.10g", header=",".join(COLUMNS), comments="")
    return write_text(path, buffer.getvalue())
