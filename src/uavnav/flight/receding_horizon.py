"""The reference of a navigated episode, re-solved as the map is discovered (receding horizon).

The grid episode runs as ever: the navigator decides each move from its belief. This planner
watches every decision (:meth:`RecedingHorizon.watch`) and keeps one minimum-snap segment ahead
of the drone, as FAST-Planner and EGO-Planner do: whenever the navigator's plan changes (a
:class:`~uavnav.plan.navigators.Decision` with ``replanned``), whenever the drone comes within
``horizon.ahead`` cells of the segment's end while the belief shows more of the plan free, and,
for a navigator that keeps no plan, every ``horizon.every`` moves, it solves a new segment:

- through at most ``horizon.cells`` cells of the plan (:func:`~uavnav.plan.navigators.
  planned_cells`; for a navigator without one, the moves it goes on to make; up to where it turns
  back), cut at the first cell the belief
  does not know to be free, so a segment never enters unknown space and ends at rest where the
  drone knows it can stop (a segment that would have nothing to fly takes the next cell anyway,
  since the grid episode moves there; the record counts those as ``entered_unknown``);
- moved off the walls, pruned and cleared (:func:`~uavnav.flight.clear_path.clear_waypoints`,
  :func:`~uavnav.trajectory.safety.ensure_clear`) in the map the belief knows: free where known
  free, an obstacle everywhere else;
- starting from the reference's own position, velocity, acceleration and jerk at the moment the
  reference passes the cell the decision was made in, so the stitched reference
  (:class:`~uavnav.trajectory.stitched.StitchedReference`) is continuous through jerk;
- slowed until feasible by re-solving with longer durations (the moving start forbids plain time
  scaling).

A segment that cannot be made clear or feasible is refused (``refused`` counts them) and the
drone keeps the one it has, which ends at rest in space it knew free. With sensor drift the
navigator's cells are its ESTIMATED ones: plans and belief are moved by the drone's estimation
offset at the decision into the TRUE frame the vehicle flies in.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from uavnav.errors import ConfigError, PathError, TrajectoryError
from uavnav.flight.airframe import airframe_by_name
from uavnav.flight.clear_path import clear_waypoints
from uavnav.flight.flatness import feasibility
from uavnav.flight.mission import CLEARANCE_INSERTIONS, FlightConfig
from uavnav.maps.grid import GridMap
from uavnav.plan.navigators import Decision, View, planned_cells
from uavnav.trajectory.min_snap import MinSnapTrajectory
from uavnav.trajectory.safety import ensure_clear, stretch_until_feasible
from uavnav.trajectory.stitched import StitchedReference
from uavnav.trajectory.timing import trapezoidal_durations

#: Time step (s) of the search for the instant the reference passes a decision's cell.
LOCATE_STEP_S = 0.01


@dataclass(frozen=True)
class HorizonConfig:
    """How far one segment reaches and when it is re-solved. Values are assumed."""

    cells: int = 8
    """Most cells of the plan one segment is smoothed through, after the drone's own."""
    ahead: int = 3
    """The plan unchanged, a segment is re-solved once the drone is fewer than this many cells
    from its end (if the belief now shows more of the plan free)."""
    every: int = 4
    """For a navigator that keeps no plan (the rule, a learner): re-solve every this many
    moves, through the moves it goes on to make."""

    def __post_init__(self) -> None:
        for name in ("cells", "ahead", "every"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise ConfigError(f"horizon.{name} must be a positive integer, got {value!r}")
        if self.ahead > self.cells:
            raise ConfigError(
                f"horizon.ahead ({self.ahead}) must not exceed horizon.cells ({self.cells})"
            )


class Segment(NamedTuple):
    """One solved segment of the stitched reference."""

    start_s: float
    """Global time it takes over (s)."""
    step: int
    """The decision it was solved at (0-based)."""
    reason: str
    """"start", "plan" (the plan changed), "off_plan" (the drone left the segment's cells),
    "horizon" (near its end), "every" (a navigator without a plan) or "stop" (the episode ended
    before the segment did)."""
    cells: np.ndarray
    """(K, 3) TRUE cells it was solved through, the drone's first."""
    waypoints_m: np.ndarray
    """(M, 3) its waypoints, the reference's position at ``start_s`` first."""
    time_scale: float
    """The factor its durations were slowed by to be feasible."""
    insertions: int
    """Midpoints inserted to clear it."""

    def to_json(self) -> dict[str, object]:
        return {
            "start_s": round(self.start_s, 6),
            "step": self.step,
            "reason": self.reason,
            "cells": self.cells.tolist(),
            "waypoints_m": np.round(self.waypoints_m, 6).tolist(),
            "time_scale": round(self.time_scale, 6),
            "clearance_insertions": self.insertions,
        }


class _Seen(NamedTuple):
    step: int
    cell: tuple[int, int, int]
    free: np.ndarray
    plan: np.ndarray | None
    replanned: bool


def shifted(array: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """``out[c] = array[c − offset]`` (False where ``c − offset`` is off the grid)."""
    out = np.zeros_like(array)
    src, dst = [], []
    for n, o in zip(array.shape, offset, strict=True):
        o = int(o)
        if abs(o) >= n:
            return out
        src.append(slice(max(0, -o), n - max(0, o)))
        dst.append(slice(max(0, o), n - max(0, -o)))
    out[tuple(dst)] = array[tuple(src)]
    return out


def _dedup(cells: np.ndarray) -> np.ndarray:
    """Consecutive repeats removed (a move that did not move)."""
    if len(cells) < 2:
        return cells
    keep = np.concatenate([[True], np.any(np.diff(cells, axis=0) != 0, axis=1)])
    return cells[keep]


@dataclass
class RecedingHorizon:
    """Watches a grid episode's decisions and keeps the reference its flight tracks."""

    grid: GridMap
    """The TRUE map: only its shape, cell size and origin are read here."""
    navigator: object
    """The navigator whose decisions are watched (asked for its plan)."""
    flight: FlightConfig
    horizon: HorizonConfig = field(default_factory=HorizonConfig)
    reference: StitchedReference | None = field(default=None, init=False)
    """What the drone tracks: every segment solved so far, stitched."""
    segments: list[Segment] = field(default_factory=list, init=False)
    refused: list[dict[str, object]] = field(default_factory=list, init=False)
    """Segments that could not be made clear or feasible: step, reason, the error."""
    entered_unknown: int = field(default=0, init=False)
    """Segments that had to take a next cell the belief did not know free."""
    _cells: list[tuple[int, int, int]] = field(default_factory=list, init=False)
    _pending: deque[_Seen] = field(default_factory=deque, init=False)
    _tau: float = field(default=0.0, init=False)
    """The instant the reference passed the last decision's cell (s)."""
    _index: int = field(default=0, init=False)
    """Where in the current segment's cells the drone is."""
    _last_free: np.ndarray | None = field(default=None, init=False)

    # -- what the episode reports -------------------------------------------------------------
    def watch(self, view: View, decision: Decision, cell: tuple[int, int, int]) -> None:
        """One decision: ``view`` it was made from, ``cell`` the drone's TRUE cell."""
        offset = np.asarray(cell) - np.asarray(view.cell)
        free = np.asarray(view.known) & ~np.asarray(view.blocked)
        if offset.any():
            free = shifted(free, offset)
        plan = planned_cells(self.navigator)
        if plan is not None:
            plan = np.asarray(plan, dtype=np.int64) + offset
        self._pending.append(_Seen(len(self._cells), cell, free, plan, decision.replanned))
        self._cells.append(cell)
        while self._pending and (
            self._pending[0].plan is not None
            or len(self._cells) - self._pending[0].step > self.horizon.cells
        ):
            self._process(self._pending.popleft())

    def finish(self, final_cell: tuple[int, int, int]) -> StitchedReference | None:
        """The episode ended in ``final_cell``: solve what was left and bring the drone to rest
        there if its segment reached beyond; the stitched reference (None if never solved)."""
        self._cells.append(tuple(int(v) for v in final_cell))  # type: ignore[arg-type]
        while self._pending:
            self._process(self._pending.popleft())
        if self.reference is None or self._last_free is None:
            return self.reference
        end = tuple(int(v) for v in self.segments[-1].cells[-1])
        if end != self._cells[-1]:
            self._tau = self._locate(self._cells[-1])
            cells = np.asarray([self._cells[-1]])
            self._solve(cells, self._last_free, len(self._cells) - 1, "stop")
        return self.reference

    # -- the planner --------------------------------------------------------------------------
    def _intended(self, seen: _Seen) -> np.ndarray:
        """TRUE cells the drone means to fly from its cell: the plan, or the moves it made."""
        if seen.plan is not None and len(seen.plan):
            cells = seen.plan
        else:
            cells = np.asarray(self._cells[seen.step : seen.step + self.horizon.cells + 1])
        cells = _dedup(np.asarray(cells, dtype=np.int64).reshape(-1, 3))
        if not len(cells) or tuple(cells[0]) != seen.cell:
            cells = np.concatenate([np.asarray([seen.cell]), cells])
        cells = cells[: self.horizon.cells + 1]
        visited: set[tuple[int, ...]] = set()
        for k, c in enumerate(map(tuple, cells)):  # up to where the drone turns back
            if c in visited:
                return cells[:k]
            visited.add(c)
        return cells

    def _committed(self, intended: np.ndarray, free: np.ndarray) -> tuple[np.ndarray, bool]:
        """The drone's cell and the known-free prefix of the rest; the next cell even if unknown
        when nothing else is free (second: whether it was)."""
        inside = self.grid.in_grid(intended)
        ok = inside.copy()
        ok[inside] = free[tuple(intended[inside].T)]
        ok[0] = True
        n = int(np.argmin(ok)) if not ok.all() else len(intended)
        if n == 1 and len(intended) > 1 and inside[1]:
            return intended[:2], True
        return intended[:n], False

    def _process(self, seen: _Seen) -> None:
        self._last_free = seen.free
        intended = self._intended(seen)
        if self.reference is None:
            if len(intended) > 1:
                cells, unknown = self._committed(intended, seen.free)
                self._solve(cells, seen.free, seen.step, "start", unknown)
            return
        self._tau = self._locate(seen.cell)
        current = self.segments[-1].cells
        found = np.flatnonzero(np.all(current[self._index :] == seen.cell, axis=1))
        on_segment = found.size > 0
        if on_segment:
            self._index += int(found[0])
        left = len(current) - 1 - self._index
        follows = (
            on_segment
            and len(intended) > 1
            and left >= 1
            and np.array_equal(current[self._index + 1], intended[1])
        )
        reason = None
        if len(intended) == 1:  # at the goal or stuck: stop here unless already stopping here
            reason = "stop" if not on_segment or left >= 1 else None
        elif seen.plan is not None and seen.replanned:
            reason = "plan"
        elif seen.plan is None and seen.step % self.horizon.every == 0:
            reason = "every"
        elif not follows:
            reason = "horizon" if on_segment and left == 0 else "off_plan"
        elif left < self.horizon.ahead:
            reason = "horizon"
        if reason is None:
            return
        cells, unknown = self._committed(intended, seen.free)
        if reason == "horizon" and len(cells) - 1 <= left:
            return  # the belief shows nothing more of the plan free yet
        self._solve(cells, seen.free, seen.step, reason, unknown)

    def _locate(self, cell: tuple[int, int, int]) -> float:
        """When the reference, from the last located instant on, passes ``cell``'s centre: its
        first close local minimum of distance (the nearest instant if it never comes close)."""
        assert self.reference is not None
        t0, t1 = self._tau, self.reference.duration
        if t1 <= t0:
            return t0
        times, points = self.reference.positions(t0, t1, LOCATE_STEP_S)
        distance = np.linalg.norm(points - self.grid.to_metric(np.asarray(cell)), axis=1)
        close = distance <= 0.5 * float(np.min(self.grid.cell_size))
        minimum = np.append(distance[:-1] <= distance[1:], True)
        hits = np.flatnonzero(close & minimum)
        return float(times[hits[0] if hits.size else int(np.argmin(distance))])

    def _solve(
        self,
        cells: np.ndarray,
        free: np.ndarray,
        step: int,
        reason: str,
        unknown: bool = False,
    ) -> None:
        """A segment from the reference's state at the located instant through ``cells``."""
        grid = self.grid
        if self.reference is None:
            state = np.zeros((4, 3))
            state[0] = grid.to_metric(cells[0])
        else:
            state = self.reference.state(self._tau)
        known = free.copy()
        known[tuple(cells.T)] = True
        goal = cells[-1]
        if len(cells) == 1:  # a stop: the map needs a second cell, the segment being left
            goal = self.segments[-1].cells[-1] if self.segments else cells[0]
            if tuple(goal) == tuple(cells[0]):
                goal = self.segments[-1].cells[0] if self.segments else goal
            known[tuple(goal)] = True
        if tuple(goal) == tuple(cells[0]):
            return  # nothing to fly to
        believed = GridMap(
            ~known,
            start=tuple(int(v) for v in cells[0]),
            goal=tuple(int(v) for v in goal),
            cell_size=grid.cell_size,
            origin=grid.origin,
            name=f"{grid.name}, as believed at step {step}",
        )
        try:
            waypoint_cells = (
                clear_waypoints(believed, cells, self.flight.clearance) if len(cells) > 1 else cells
            )
            waypoints = grid.to_metric(waypoint_cells)
            waypoints[0] = state[0]
            if len(waypoints) == 1:
                waypoints = np.stack([state[0], grid.to_metric(cells[-1])])
            if len(waypoints) > 2 and np.linalg.norm(waypoints[1] - state[0]) <= 1e-6:
                waypoints = np.delete(waypoints, 1, axis=0)
            if np.linalg.norm(waypoints[-1] - waypoints[0]) <= 1e-6 and len(waypoints) == 2:
                if not np.any(state[1:]):
                    return  # already at rest there
                raise TrajectoryError("the drone passes the cell it must stop in")
            trajectory, scale, insertions = self._smooth(waypoints, state[1:], believed)
        except (TrajectoryError, ConfigError, PathError) as exc:
            self.refused.append({"step": step, "reason": reason, "error": str(exc)})
            return
        if self.reference is None:
            self.reference = StitchedReference.of(trajectory)
        else:
            self.reference = self.reference.then(self._tau, trajectory)
        self.entered_unknown += unknown
        self.segments.append(Segment(self._tau, step, reason, cells, waypoints, scale, insertions))
        self._index = 0

    def _smooth(
        self, waypoints: np.ndarray, moving: np.ndarray, believed: GridMap
    ) -> tuple[MinSnapTrajectory, float, int]:
        """Minimum snap from the moving start through ``waypoints``, cleared in ``believed``
        and slowed (by longer durations, re-solved) until feasible."""
        config = self.flight
        airframe = airframe_by_name(config.airframe)
        scale = [1.0]

        def check(trajectory: MinSnapTrajectory) -> str | None:
            report = feasibility(trajectory, airframe, config.limits)
            return None if report.feasible else report.active_limit

        def build(points: np.ndarray) -> MinSnapTrajectory:
            durations = trapezoidal_durations(points, config.v_max, config.a_max)

            def slowed(factor: float) -> MinSnapTrajectory:
                return MinSnapTrajectory.through(
                    points, durations * factor, start_derivatives=moving
                )

            stretched = stretch_until_feasible(slowed, check)
            scale[0] = stretched.factor
            return stretched.trajectory

        budget = max(CLEARANCE_INSERTIONS, 2 * len(waypoints))
        clear = ensure_clear(
            build,
            waypoints,
            believed,
            config.clearance,
            max_insertions=budget,
        )
        if not math.isfinite(clear.trajectory.duration):
            raise TrajectoryError("a segment of infinite duration")
        return clear.trajectory, scale[0], clear.insertions
