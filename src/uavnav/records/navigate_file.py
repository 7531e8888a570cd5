"""``navigate.json``: one navigator's episodes, one a seed, through a sensor on a map it has never
seen (or on the known map).

Written by ``uavnav navigate`` (:mod:`uavnav.jobs.navigate`), by ``uavnav fly --path POLICY``
(the episodes it flew) and, as ``navigate/NAME.json``, once per row of a compare run with a sensor
(:mod:`uavnav.jobs.compare_unknown`); the report reads those rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uavnav.errors import RunFolderError
from uavnav.io import write_json
from uavnav.records.json_file import parse_whole, read_json

#: The keys every episode must hold (the others came later: absent in older files).
EPISODE_KEYS = (
    "seed",
    "success",
    "outcome",
    "steps",
    "steps_over_oracle",
    "collisions",
    "replans",
    "decision_ms",
)


def _present(fields: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in fields.items() if v is not None}


@dataclass(frozen=True)
class DecisionTimes:
    """Wall-clock time of the navigator's decisions in one episode (ms; None: it made none)."""

    mean: float | None
    max: float | None
    first: float | None = None
    """The first decision (a learned planner plans in it); absent in older files."""

    def to_json(self) -> dict[str, Any]:
        out = {"mean": self.mean, "max": self.max}
        if self.first is not None or self.mean is None:
            out["first"] = self.first
        return out

    @classmethod
    def of(cls, ms: list[float]) -> DecisionTimes:
        """The times of ``ms``, one a decision."""
        if not ms:
            return cls(None, None, None)
        return cls(float(np.mean(ms)), float(np.max(ms)), float(ms[0]))


@dataclass(frozen=True, eq=False)
class NavigateEpisode:
    """What one episode did."""

    seed: int
    success: bool
    outcome: str
    """goal, obstacle, timeout or stuck."""
    steps: int
    steps_over_oracle: float | None
    """``steps`` over the oracle's (None when the episode did not arrive)."""
    collisions: int
    """Moves into an obstacle of the TRUE map."""
    replans: int
    decision_ms: DecisionTimes
    oracle_steps: int | None = None
    """A*'s steps on the true map (None in older files)."""
    expansions: int | None = None
    """Search nodes the navigator expanded (None in older files)."""
    path: list[list[int]] | None = None
    """The true cells visited, start inclusive (None in older files)."""
    flight: dict[str, Any] | None = None
    """``uavnav navigate --fly``'s note of the episode's flight (its file, outcome, clearance)."""

    def to_json(self) -> dict[str, Any]:
        """The episode's entry of ``episodes``, keys in the written order."""
        out: dict[str, Any] = {
            "seed": self.seed,
            "success": self.success,
            "outcome": self.outcome,
            "steps": self.steps,
        }
        if self.oracle_steps is not None:
            out["oracle_steps"] = self.oracle_steps
        out["steps_over_oracle"] = self.steps_over_oracle
        out.update(collisions=self.collisions, replans=self.replans)
        if self.expansions is not None:
            out["expansions"] = self.expansions
        out["decision_ms"] = self.decision_ms.to_json()
        return {**out, **_present({"path": self.path, "flight": self.flight})}

    def __eq__(self, other: object) -> bool:
        return isinstance(other, NavigateEpisode) and self.to_json() == other.to_json()

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> NavigateEpisode:
        ms = data["decision_ms"]
        path = data.get("path")
        return cls(
            seed=data["seed"],
            success=data["success"],
            outcome=data["outcome"],
            steps=data["steps"],
            steps_over_oracle=data["steps_over_oracle"],
            collisions=data["collisions"],
            replans=data["replans"],
            decision_ms=DecisionTimes(ms["mean"], ms["max"], ms.get("first")),
            oracle_steps=data.get("oracle_steps"),
            expansions=data.get("expansions"),
            path=None if path is None else [list(c) for c in path],
            flight=data.get("flight"),
        )


@dataclass(frozen=True)
class NavigateFile:
    """All of ``navigate.json``. Which settings it records depends on its writer: ``uavnav
    navigate`` and a compare row the resolved ``sensor``, ``belief`` and ``max_steps``; ``uavnav
    fly --path`` the whole ``navigate`` settings."""

    map: dict[str, Any]
    """The map's description (:meth:`uavnav.maps.GridMap.describe`)."""
    policy: str
    """The navigator's name."""
    summary: dict[str, Any]
    """Over the episodes (:func:`uavnav.jobs.navigate.episode_summary`)."""
    episodes: tuple[NavigateEpisode, ...]
    learned: bool | None = None
    """A compare row's: whether the navigator learned (None elsewhere)."""
    navigate: dict[str, Any] | None = None
    """``uavnav fly --path``'s: the navigate settings it ran with."""
    sensor: dict[str, Any] | None = None
    """The resolved sensor, with its beam count."""
    belief: dict[str, Any] | None = None
    """The belief model's five numbers."""
    max_steps: int | None = None
    flight: dict[str, Any] | None = None
    """``uavnav navigate --fly``'s: the flight and horizon settings and the flights' summary."""

    def to_json(self) -> dict[str, Any]:
        """The file's JSON object, keys in the written order (absent ones left out)."""
        head = {
            "map": self.map,
            "policy": self.policy,
            "learned": self.learned,
            "navigate": self.navigate,
            "sensor": self.sensor,
            "belief": self.belief,
            "max_steps": self.max_steps,
        }
        out = {**_present(head), "summary": self.summary}
        out["episodes"] = [e.to_json() for e in self.episodes]
        return {**out, **_present({"flight": self.flight})}


def write_navigate(path: Path, record: NavigateFile) -> Path:
    """Write ``record`` as ``path`` (atomically)."""
    return write_json(path, record.to_json())


def read_navigate(path: Path) -> NavigateFile:
    """Read and check ``navigate.json`` (or a compare run's ``navigate/NAME.json``)."""
    data = read_json(path, "episodes through the sensor")
    return parse_whole(path, lambda: _parse(path, data))


def _parse(path: Path, data: Any) -> NavigateFile:
    if not isinstance(data, dict) or not isinstance(data.get("episodes"), list):
        raise RunFolderError(f"{path} must hold a JSON object with a list under 'episodes'")
    for i, e in enumerate(data["episodes"]):
        lacking = [k for k in EPISODE_KEYS if k not in e]
        if lacking:
            raise RunFolderError(f"{path} episodes[{i}] lacks key(s) {lacking}")
    return NavigateFile(
        map=data.get("map", {}),
        policy=data.get("policy", path.stem),
        summary=data.get("summary", {}),
        episodes=tuple(NavigateEpisode.from_json(e) for e in data["episodes"]),
        learned=data.get("learned"),
        navigate=data.get("navigate"),
        sensor=data.get("sensor"),
        belief=data.get("belief"),
        max_steps=data.get("max_steps"),
        flight=data.get("flight"),
    )
