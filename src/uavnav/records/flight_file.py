"""The flight record: one flown path, as ``flight.json`` holds it (docs/run-folder.md).

Three files hold it: a compare run's ``flight/<variant>.json`` (a list, indented;
:func:`uavnav.jobs.compare.fly_learner`), ``uavnav fly``'s ``flight.json`` (a list on one line;
:mod:`uavnav.jobs.flight_folder`) and ``uavnav navigate --fly``'s ``flight_seed{K}.json`` (one
record, indented; :mod:`uavnav.flight.discovered`). A path flown by :mod:`uavnav.flight.mission`
carries the planning fields (``waypoints_cells`` …, ``active_limit``); a flight flown as its map
was discovered carries the episode's (``episode_outcome`` …, ``segments``). The report reads a
compare run's files into these records.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from uavnav.errors import RunFolderError
from uavnav.io import write_json, write_text
from uavnav.records.json_file import cells_array, parse_whole, read_json

#: The keys a compare run's flight record must hold (the report draws and counts them).
COMPARE_KEYS = (
    "label",
    "seed",
    "grid_path",
    "waypoints_cells",
    "planned_length_cells",
    "rmse_m",
    "t",
    "reference",
    "flown",
)

#: Fields written even when None (a path flown without a seed, no disturbance, no obstacle).
_ALWAYS = ("label", "seed", "min_clearance_m", "disturbance")

#: Fields held as arrays (written back as the lists they were).
_ARRAYS = ("grid_path", "waypoints_cells", "waypoints_m", "t", "reference", "flown")


@dataclass(frozen=True, eq=False)
class FlightRecord:
    """One flown path; positions in metres, times in seconds, lengths as named. A field is None
    where its writer does not record it (or an older file lacks it); the order of the fields is
    the order of the keys in the file."""

    label: str
    seed: int | None
    """The learner's seed (None: a path flown on its own)."""
    grid_path: np.ndarray
    """The grid path flown, in cells (K, 3)."""
    rmse_m: float
    """RMS distance of the flown position from the reference."""
    t: np.ndarray
    """Sample times (50 Hz, the last kept)."""
    reference: np.ndarray
    """The reference position at ``t`` (n, 3)."""
    flown: np.ndarray
    """The flown position at ``t`` (n, 3)."""
    airframe: str | None = None
    episode_outcome: str | None = None
    """A discovered flight's: how its navigate episode ended."""
    reached_goal: bool | None = None
    flown_to_cell: list[int] | None = None
    waypoints_cells: np.ndarray | None = None
    """The pruned waypoints (M, 3) in cells."""
    waypoints_m: np.ndarray | None = None
    planned_length_cells: float | None = None
    planned_length_m: float | None = None
    flown_length_m: float | None = None
    duration_s: float | None = None
    max_error_m: float | None = None
    min_clearance_m: float | None = None
    """The flown samples' closest approach to an obstacle cell's box."""
    clearance_m: float | None = None
    """The configured clearance."""
    below_clearance: bool | None = None
    collision: bool | None = None
    collisions: int | None = None
    """A discovered flight's: flown samples inside an obstacle of the true map or off it."""
    replans: int | None = None
    replans_refused: int | None = None
    refusals: list[Any] | None = None
    entered_unknown: Any = None
    replan_jumps: dict[str, float] | None = None
    disturbance: dict[str, Any] | None = None
    """The disturbance's seed and changed fields (None: flown undisturbed)."""
    snap_cost: float | None = None
    peak_thrust_n: float | None = None
    peak_tilt_deg: float | None = None
    reference_peak_body_rate: float | None = None
    reference_peak_rotor_thrust_fraction: float | None = None
    time_scale: float | None = None
    clearance_insertions: int | None = None
    segments: list[dict[str, Any]] | None = None
    active_limit: str | None = None
    true_map: dict[str, Any] | None = None
    """``uavnav fly`` of a navigated path: the safety numbers on the true map."""

    def to_json(self) -> dict[str, Any]:
        """The record's JSON object, keys in the written order (absent ones left out)."""
        out: dict[str, Any] = {}
        for name in _ORDER:
            value = getattr(self, name)
            if value is None and name not in _ALWAYS:
                continue
            out[name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out

    def __eq__(self, other: object) -> bool:
        return isinstance(other, FlightRecord) and self.to_json() == other.to_json()

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FlightRecord:
        """The record of a JSON object (keys it does not know are not kept)."""
        given = {k: data[k] for k in _ORDER if k in data}
        for name in _ARRAYS:
            if given.get(name) is not None:
                given[name] = np.asarray(given[name])
        return cls(**{"seed": None, **given})


#: The written order of the keys: a mission flight's and a discovered flight's interleaved.
_ORDER = (
    "label",
    "seed",
    "airframe",
    "episode_outcome",
    "reached_goal",
    "flown_to_cell",
    "grid_path",
    "waypoints_cells",
    "waypoints_m",
    "planned_length_cells",
    "planned_length_m",
    "flown_length_m",
    "duration_s",
    "rmse_m",
    "max_error_m",
    "min_clearance_m",
    "clearance_m",
    "below_clearance",
    "collision",
    "collisions",
    "replans",
    "replans_refused",
    "refusals",
    "entered_unknown",
    "replan_jumps",
    "disturbance",
    "snap_cost",
    "peak_thrust_n",
    "peak_tilt_deg",
    "reference_peak_body_rate",
    "reference_peak_rotor_thrust_fraction",
    "time_scale",
    "clearance_insertions",
    "segments",
    "active_limit",
    "t",
    "reference",
    "flown",
    "true_map",
)
assert set(_ORDER) == {f.name for f in fields(FlightRecord)}


def write_compare_flights(path: Path, records: list[FlightRecord]) -> Path:
    """A compare run's ``flight/<variant>.json`` (indented, atomically)."""
    return write_json(path, [r.to_json() for r in records])


def write_fly_flights(path: Path, records: list[FlightRecord]) -> Path:
    """``uavnav fly``'s ``flight.json`` (one line, atomically)."""
    return write_text(path, json.dumps([r.to_json() for r in records]) + "\n")


def write_flight(path: Path, record: FlightRecord) -> Path:
    """``uavnav navigate --fly``'s ``flight_seed{K}.json``: one record (indented, atomically)."""
    return write_json(path, record.to_json())


def read_flights(path: Path, *, seeded: bool = True) -> list[FlightRecord]:
    """Read and check a list of flight records: a compare run's ``flight/<variant>.json``, every
    record with its learner's seed, or (``seeded=False``) ``uavnav fly``'s ``flight.json``."""
    data = read_json(path, "flight records")
    return parse_whole(path, lambda: _parse(path, data, seeded))


def _parse(path: Path, data: Any, seeded: bool) -> list[FlightRecord]:
    if not isinstance(data, list):
        raise RunFolderError(f"{path} must hold a list of flight records")
    out = []
    for i, rec in enumerate(data):
        where = f"{path} [{i}]"
        lacking = [k for k in COMPARE_KEYS if k not in rec]
        if lacking:
            raise RunFolderError(f"{where} lacks key(s) {lacking}")
        t = np.asarray(rec["t"], dtype=float)
        ref = cells_array(rec["reference"], f"{where}.reference")
        flown = cells_array(rec["flown"], f"{where}.flown")
        if not (len(t) == len(ref) == len(flown)):
            raise RunFolderError(
                f"{where}: t, reference and flown must have one entry per sample, got "
                f"{len(t)}, {len(ref)}, {len(flown)}"
            )
        for name in ("grid_path", "waypoints_cells"):
            cells_array(rec[name], f"{where}.{name}")
        float(rec["planned_length_cells"]) + float(rec["rmse_m"])  # numbers, or refused
        if seeded or rec["seed"] is not None:
            int(rec["seed"])
        out.append(FlightRecord.from_json(rec))
    return out


def read_flight(path: Path) -> FlightRecord:
    """Read ``uavnav navigate --fly``'s ``flight_seed{K}.json``: one record."""
    data = read_json(path, "a flight record")
    if not isinstance(data, dict):
        raise RunFolderError(f"{path} must hold one flight record (a JSON object)")
    lacking = [
        k for k in ("label", "grid_path", "rmse_m", "t", "reference", "flown") if k not in data
    ]
    if lacking:
        raise RunFolderError(f"{path} lacks key(s) {lacking}")
    return parse_whole(path, lambda: FlightRecord.from_json(data))
