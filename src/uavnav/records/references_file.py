"""``references.json``: what a compare run's learners are judged against, nothing learned.

A* (optimal steps) and any-angle (shortest length), the learning-free rule's own greedy roll-out
without (``rule``) and with (``rule_memory``) the per-episode visit memory, and value iteration
on the MDP's own rewards (``mdp_planning``). Written once per comparison
(:func:`uavnav.jobs.compare.references`), read by the report.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uavnav.errors import RunFolderError
from uavnav.io import write_json
from uavnav.records.json_file import cells_array, parse_whole, read_json

#: The planner references, in the written order.
PLANNERS = ("astar", "anyangle")
#: The learning-free references, without and with the visit memory.
RULE_REFERENCES = ("rule", "rule_memory")
_PLANNER_KEYS = ("steps", "length", "waypoints")
_ROLLOUT_KEYS = ("success", "steps")
_PLANNING_KEYS = ("success", "steps", "outcome", "gamma")


def _list(cells: np.ndarray | None) -> list | None:
    return None if cells is None else np.asarray(cells).tolist()


def _same(a: Any, b: Any) -> bool:
    return type(a) is type(b) and a.to_json() == b.to_json()


@dataclass(frozen=True, eq=False)
class PlannerReference:
    """A planner's path from the start to the goal (grid cells, grid units)."""

    steps: int
    length: float
    """Length after waypoint pruning."""
    waypoints: np.ndarray
    """The pruned waypoints (n, 3), cells as written."""
    grid_length: float | None = None
    """Length before pruning (None in files written before it was recorded)."""

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "steps": self.steps,
            "length": self.length,
            "waypoints": _list(self.waypoints),
        }
        if self.grid_length is not None:
            out["grid_length"] = self.grid_length
        return out

    def __eq__(self, other: object) -> bool:
        return _same(self, other)


@dataclass(frozen=True, eq=False)
class RolloutReference:
    """A one-episode greedy roll-out from the start; the path and its lengths only when it
    arrives."""

    success: bool
    steps: int
    outcome: str | None = None
    """goal, obstacle or timeout (None in files that did not record it)."""
    cells: np.ndarray | None = None
    """Visited cells (n, 3), start inclusive."""
    grid_length: float | None = None
    """Length of ``cells``."""
    length: float | None = None
    """Length after waypoint pruning, as for the planners."""
    waypoints: np.ndarray | None = None
    """The pruned waypoints (n, 3)."""

    def to_json(self) -> dict[str, Any]:
        """The entry's JSON object, keys in the written order (absent ones left out)."""
        out: dict[str, Any] = {"success": self.success, "steps": self.steps}
        fields = {
            "outcome": self.outcome,
            "cells": _list(self.cells),
            "grid_length": self.grid_length,
            "length": self.length,
            "waypoints": _list(self.waypoints),
        }
        out.update({k: v for k, v in fields.items() if v is not None})
        return out

    def __eq__(self, other: object) -> bool:
        return _same(self, other)


@dataclass(frozen=True, eq=False)
class MdpPlanningReference(RolloutReference):
    """Value iteration on the MDP's own rewards (nothing learned), rolled out greedily: the
    rule's fields plus the discount and how the sweeps ended."""

    gamma: float = 0.0
    sweeps: int | None = None
    """Value-iteration sweeps made (None in files that did not record them)."""
    converged: bool | None = None
    """Whether the sweeps converged (None in files that did not record it)."""

    def to_json(self) -> dict[str, Any]:
        out = {**super().to_json(), "gamma": self.gamma}
        if self.sweeps is not None:
            out["sweeps"] = self.sweeps
        if self.converged is not None:
            out["converged"] = self.converged
        return out


@dataclass(frozen=True)
class ReferencesFile:
    """All of ``references.json``; the roll-outs are None in runs written before they were
    recorded."""

    astar: PlannerReference
    anyangle: PlannerReference
    rule: RolloutReference | None = None
    rule_memory: RolloutReference | None = None
    mdp_planning: MdpPlanningReference | None = None

    def planners(self) -> dict[str, PlannerReference]:
        """A* and any-angle by name."""
        return {"astar": self.astar, "anyangle": self.anyangle}

    def rules(self) -> dict[str, RolloutReference]:
        """The rule's roll-outs the file holds, by name (``rule``, ``rule_memory``)."""
        found = {"rule": self.rule, "rule_memory": self.rule_memory}
        return {k: v for k, v in found.items() if v is not None}

    def to_json(self) -> dict[str, Any]:
        """The file's JSON object, keys in the written order (absent ones left out)."""
        out: dict[str, Any] = {k: v.to_json() for k, v in self.planners().items()}
        out.update({k: v.to_json() for k, v in self.rules().items()})
        if self.mdp_planning is not None:
            out["mdp_planning"] = self.mdp_planning.to_json()
        return out


def write_references(path: Path, record: ReferencesFile) -> Path:
    """Write ``record`` as ``path`` (atomically)."""
    return write_json(path, record.to_json())


def read_references(path: Path) -> ReferencesFile:
    """Read and check ``references.json``."""
    data = read_json(path, "planner references")
    return parse_whole(path, lambda: _parse(path, data))


def _parse(path: Path, data: Any) -> ReferencesFile:
    entry = data.get if isinstance(data, dict) else (lambda _: None)
    astar, anyangle = (_parse_planner(path, name, entry(name)) for name in PLANNERS)
    rule, memory = (_parse_rollout(path, name, entry(name)) for name in RULE_REFERENCES)
    return ReferencesFile(
        astar=astar,
        anyangle=anyangle,
        rule=rule,
        rule_memory=memory,
        mdp_planning=_parse_planning(path, entry("mdp_planning")),
    )


def _cells(value: Any, where: str) -> np.ndarray:
    """Checked cells, with the numbers as written (integers stay integers)."""
    checked = cells_array(value, where)
    written = np.asarray(value)
    return written if written.dtype.kind in "iu" else checked


def _parse_planner(path: Path, name: str, rec: Any) -> PlannerReference:
    if not isinstance(rec, dict) or any(k not in rec for k in _PLANNER_KEYS):
        raise RunFolderError(f"{path} must hold {name!r}: {{steps, length, waypoints}}")
    return PlannerReference(
        steps=int(rec["steps"]),
        length=float(rec["length"]),
        waypoints=_cells(rec["waypoints"], f"{path} {name}.waypoints"),
        grid_length=rec.get("grid_length"),
    )


def _rollout_fields(path: Path, name: str, rec: dict[str, Any]) -> dict[str, Any]:
    arrays = {
        key: _cells(rec[key], f"{path} {name}.{key}") if rec["success"] else None
        for key in ("cells", "waypoints")
        if key in rec
    }
    return {
        "success": rec["success"],
        "steps": rec["steps"],
        "outcome": rec.get("outcome"),
        "grid_length": rec.get("grid_length"),
        "length": rec.get("length"),
        **arrays,
    }


def _parse_rollout(path: Path, name: str, rec: Any) -> RolloutReference | None:
    if rec is None:
        return None
    if not isinstance(rec, dict) or any(k not in rec for k in _ROLLOUT_KEYS):
        raise RunFolderError(f"{path}: {name!r} must hold {{success, steps, ...}}")
    return RolloutReference(**_rollout_fields(path, name, rec))


def _parse_planning(path: Path, rec: Any) -> MdpPlanningReference | None:
    if rec is None:
        return None
    if not isinstance(rec, dict) or any(k not in rec for k in _PLANNING_KEYS):
        keys = ", ".join(_PLANNING_KEYS)
        raise RunFolderError(f"{path}: 'mdp_planning' must hold {{{keys}, ...}}")
    return MdpPlanningReference(
        **_rollout_fields(path, "mdp_planning", rec),
        gamma=rec["gamma"],
        sweeps=rec.get("sweeps"),
        converged=rec.get("converged"),
    )
