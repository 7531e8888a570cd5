"""The flat outputs a trajectory hands to a controller.

A quadrotor is differentially flat in position and yaw: thrust, attitude, body rates and angular
accelerations all follow from position and its derivatives up to snap, plus yaw and its first two
derivatives. Every reference (minimum-snap, a circle in a test, a hover) returns this record.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np


class FlatOutput(NamedTuple):
    """Flat outputs at one or many times; arrays are (..., 3) for vectors and (...) for yaw."""

    position: np.ndarray
    """m, world frame (x along grid rows, y along cols, z up)."""
    velocity: np.ndarray
    """m/s."""
    acceleration: np.ndarray
    """m/s²."""
    jerk: np.ndarray
    """m/s³."""
    snap: np.ndarray
    """m/s⁴."""
    yaw: np.ndarray
    """rad."""
    yaw_rate: np.ndarray
    """rad/s."""
    yaw_acceleration: np.ndarray
    """rad/s²."""


class Reference(Protocol):
    """Anything a controller can track: a duration and flat outputs as a pure function of time."""

    @property
    def duration(self) -> float:
        """Seconds from start to end (the reference holds its end state afterwards)."""
        ...

    def flat(self, t: float | np.ndarray) -> FlatOutput:
        """Flat outputs at time(s) t (seconds)."""
        ...
