"""A reference made of trajectories that each take over from the last at a replan time.

A receding-horizon planner re-solves the rest of its flight while flying it: piece k starts at
global time ``starts[k]`` and is followed until ``starts[k + 1]``, where the next piece, solved
from piece k's state at that instant, takes over. When each piece starts from the previous one's
position, velocity, acceleration and jerk (``MinSnapTrajectory.through(..., start_derivatives=)``)
the stitched reference is continuous through jerk; snap may jump at a replan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavnav.errors import TrajectoryError
from uavnav.trajectory.flat import FlatOutput
from uavnav.trajectory.min_snap import MinSnapTrajectory


@dataclass(frozen=True, eq=False)
class StitchedReference:
    """Pieces followed one after another from their start times: a
    :class:`~uavnav.trajectory.flat.Reference` (the last piece's end is held afterwards)."""

    pieces: tuple[MinSnapTrajectory, ...]
    """The trajectories, each in its own local time (0 at its start)."""
    starts: tuple[float, ...]
    """Global time (s) each piece takes over; the first is 0, the rest increasing."""

    def __post_init__(self) -> None:
        if not self.pieces or len(self.pieces) != len(self.starts):
            raise TrajectoryError("a stitched reference needs one start time per piece, ≥ 1")
        starts = np.asarray(self.starts, dtype=float)
        if starts[0] != 0.0 or np.any(np.diff(starts) < 0):
            raise TrajectoryError(f"piece start times must begin at 0 and not decrease: {starts}")

    @classmethod
    def of(cls, first: MinSnapTrajectory) -> StitchedReference:
        return cls((first,), (0.0,))

    def then(self, t: float, piece: MinSnapTrajectory) -> StitchedReference:
        """This reference followed until ``t`` (s), then ``piece`` from its own time 0."""
        if t < self.starts[-1]:
            raise TrajectoryError(f"a piece cannot take over at {t} s, before {self.starts[-1]} s")
        return StitchedReference((*self.pieces, piece), (*self.starts, float(t)))

    @property
    def duration(self) -> float:
        return self.starts[-1] + self.pieces[-1].duration

    def flat(self, t: float | np.ndarray) -> FlatOutput:
        """Flat outputs at time(s) ``t``, each from the piece in charge then."""
        times = np.asarray(t, dtype=float)
        flat_t = np.atleast_1d(times)
        owner = np.searchsorted(np.asarray(self.starts), flat_t, side="right") - 1
        owner = np.clip(owner, 0, len(self.pieces) - 1)
        out: list[np.ndarray] | None = None
        for k in np.unique(owner):
            mask = owner == k
            local = self.pieces[k].flat(flat_t[mask] - self.starts[k])
            if out is None:
                out = [np.empty((flat_t.size, *np.shape(v)[1:])) for v in local]
            for dest, value in zip(out, local, strict=True):
                dest[mask] = value
        assert out is not None
        if times.ndim == 0:
            return FlatOutput(*(v[0] for v in out))
        return FlatOutput(*out)

    def state(self, t: float) -> np.ndarray:
        """(4, 3) position, velocity, acceleration and jerk at ``t``: what a new piece starting
        then must match."""
        f = self.flat(float(t))
        return np.stack([f.position, f.velocity, f.acceleration, f.jerk])

    def positions(self, t0: float, t1: float, step: float) -> tuple[np.ndarray, np.ndarray]:
        """Times from ``t0`` to ``t1`` every ``step`` seconds (both ends included) and the
        positions there."""
        n = max(1, int(np.ceil((t1 - t0) / step)))
        times = np.linspace(t0, t1, n + 1)
        return times, self.flat(times).position
