"""``eval.json``: each seed's greedy roll-out of one trained learner, beside the A* optimum.

Written once per training run (:mod:`uavnav.jobs.train_run`), read by the report, ``uavnav fly
--path eval.json``, the sweep's results and a resumed comparison.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uavnav.errors import RunFolderError
from uavnav.io import write_json
from uavnav.records.json_file import cells_array, parse_whole, read_json

#: The outcomes a greedy roll-out may end in.
OUTCOMES = ("goal", "obstacle", "timeout")
_SEED_KEYS = ("seed", "success", "steps", "outcome", "path")
_LEARNING_VS_RULE_KEYS = ("rule_agreement", "learned_only", "delta_probe")


@dataclass(frozen=True, eq=False)
class GreedyEval:
    """One seed's greedy roll-out from the start."""

    seed: int
    success: bool
    steps: int
    outcome: str
    path: np.ndarray
    """Visited cells (n, 3), start inclusive (int)."""
    greedy_actions: np.ndarray | None
    """(R, C, A) action index per cell, −1 on obstacles; None for a run with a sensor (there
    the action at a cell depends on what was seen on the way)."""

    def to_json(self) -> dict[str, Any]:
        """The seed's entry of ``seeds``, keys in the written order."""
        out: dict[str, Any] = {
            "seed": self.seed,
            "success": self.success,
            "steps": self.steps,
            "outcome": self.outcome,
            "path": np.asarray(self.path).tolist(),
        }
        if self.greedy_actions is not None:
            out["greedy_actions"] = np.asarray(self.greedy_actions).tolist()
        return out

    def __eq__(self, other: object) -> bool:
        return isinstance(other, GreedyEval) and self.to_json() == other.to_json()


@dataclass(frozen=True)
class ProbeRollout:
    """One seed's greedy roll-out at a probed tie-break δ: did it arrive, in how many steps."""

    seed: int
    success: bool
    steps: int

    def to_json(self) -> dict[str, Any]:
        return {"seed": self.seed, "success": self.success, "steps": self.steps}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ProbeRollout:
        return cls(seed=data["seed"], success=data["success"], steps=data["steps"])


@dataclass(frozen=True)
class DeltaProbe:
    """Every seed's roll-out with the tie-break at ``delta`` (the same networks)."""

    delta: float
    seeds: tuple[ProbeRollout, ...]

    def to_json(self) -> dict[str, Any]:
        return {"delta": self.delta, "seeds": [s.to_json() for s in self.seeds]}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> DeltaProbe:
        return cls(data["delta"], tuple(ProbeRollout.from_json(s) for s in data["seeds"]))


@dataclass(frozen=True)
class LearningVsRule:
    """How much of a tie-break learner's greedy roll-out is learned, per seed."""

    tiebreak_delta: float | None
    """The learner's own δ (None in files written before it was recorded)."""
    rule_agreement: tuple[float, ...]
    """Per seed, the share of its greedy moves that equal the learning-free rule's."""
    learned_only: tuple[ProbeRollout, ...]
    """Per seed, the roll-out at δ = 0: the network's argmax alone."""
    delta_probe: tuple[DeltaProbe, ...]
    """The roll-outs at each probed δ."""

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if self.tiebreak_delta is not None:
            out["tiebreak_delta"] = self.tiebreak_delta
        out["rule_agreement"] = list(self.rule_agreement)
        out["learned_only"] = [r.to_json() for r in self.learned_only]
        out["delta_probe"] = [p.to_json() for p in self.delta_probe]
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> LearningVsRule:
        return cls(
            tiebreak_delta=data.get("tiebreak_delta"),
            rule_agreement=tuple(data["rule_agreement"]),
            learned_only=tuple(ProbeRollout.from_json(r) for r in data["learned_only"]),
            delta_probe=tuple(DeltaProbe.from_json(p) for p in data["delta_probe"]),
        )


@dataclass(frozen=True)
class EvalFile:
    """All of ``eval.json``: which learner, on which map, and each seed's greedy roll-out."""

    variant: str
    switches: dict[str, Any] | None
    """The learner's switches (None in files written before they were recorded)."""
    map: dict[str, Any] | None
    """The map's description (:meth:`uavnav.maps.GridMap.describe`)."""
    astar_steps: int | None
    """A*'s steps on the map: the optimum the roll-outs are scored against."""
    seeds: tuple[GreedyEval, ...]
    sensor: dict[str, Any] | None = None
    """The resolved sensor of a run that sees through one; None for the known map."""
    learning_vs_rule: LearningVsRule | None = None
    """For a tie-break learner; None for the others."""

    def by_seed(self) -> dict[int, GreedyEval]:
        """The roll-outs keyed by seed."""
        return {s.seed: s for s in self.seeds}

    def to_json(self) -> dict[str, Any]:
        """The file's JSON object, keys in the written order (absent ones left out)."""
        head = {"variant": self.variant, "switches": self.switches, "map": self.map}
        out: dict[str, Any] = {k: v for k, v in head.items() if v is not None}
        if self.astar_steps is not None:
            out["astar_steps"] = self.astar_steps
        if self.sensor is not None:
            out["sensor"] = self.sensor
        out["seeds"] = [s.to_json() for s in self.seeds]
        if self.learning_vs_rule is not None:
            out["learning_vs_rule"] = self.learning_vs_rule.to_json()
        return out


def write_eval(path: Path, record: EvalFile) -> Path:
    """Write ``record`` as ``path`` (atomically)."""
    return write_json(path, record.to_json())


def read_eval(path: Path, grid_shape: tuple[int, ...] | None = None) -> EvalFile:
    """Read and check ``eval.json``. With ``grid_shape`` (the report's), every seed of a run
    without a sensor must carry a greedy action field of that shape."""
    data = read_json(path, "greedy evaluation")
    return parse_whole(path, lambda: _parse(path, data, grid_shape))


def _parse(path: Path, data: Any, grid_shape: tuple[int, ...] | None) -> EvalFile:
    seeds = data.get("seeds") if isinstance(data, dict) else None
    if not isinstance(seeds, list) or not seeds:
        raise RunFolderError(f"{path} must hold a non-empty list under 'seeds'")
    sensor = data.get("sensor")
    sensing = (sensor or {}).get("kind", "none") != "none"
    need_actions = grid_shape is not None and not sensing
    parsed = tuple(
        _parse_seed(rec, f"{path} seeds[{i}]", grid_shape if need_actions else None)
        for i, rec in enumerate(seeds)
    )
    lvr = data.get("learning_vs_rule")
    return EvalFile(
        variant=str(data.get("variant", path.parent.name or "eval")),
        switches=data.get("switches"),
        map=data.get("map"),
        astar_steps=data.get("astar_steps"),
        seeds=parsed,
        sensor=sensor,
        learning_vs_rule=None if lvr is None else _parse_learning_vs_rule(path, lvr, len(parsed)),
    )


def _parse_seed(rec: Any, where: str, grid_shape: tuple[int, ...] | None) -> GreedyEval:
    if not isinstance(rec, dict):
        raise RunFolderError(f"{where} must be a JSON object")
    keys = (*_SEED_KEYS, *(() if grid_shape is None else ("greedy_actions",)))
    lacking = [k for k in keys if k not in rec]
    if lacking:
        raise RunFolderError(f"{where} lacks key(s) {lacking}")
    if rec["outcome"] not in OUTCOMES:
        raise RunFolderError(
            f"{where}: outcome {rec['outcome']!r}, expected goal, obstacle or timeout"
        )
    path = cells_array(rec["path"], f"{where}.path").astype(np.int64)
    actions = None
    if "greedy_actions" in rec:
        actions = np.asarray(rec["greedy_actions"], dtype=np.int64)
    if grid_shape is not None and actions is not None:
        if actions.shape != tuple(grid_shape):
            raise RunFolderError(
                f"{where}: greedy_actions has shape {actions.shape}, expected the map's "
                f"{tuple(grid_shape)}"
            )
        if actions.min() < -1 or actions.max() > 5:
            raise RunFolderError(f"{where}: greedy_actions must be -1 (obstacle) or 0..5")
    return GreedyEval(
        seed=int(rec["seed"]),
        success=bool(rec["success"]),
        steps=int(rec["steps"]),
        outcome=str(rec["outcome"]),
        path=path,
        greedy_actions=actions,
    )


def _parse_learning_vs_rule(path: Path, rec: Any, n_seeds: int) -> LearningVsRule:
    if not isinstance(rec, dict) or any(k not in rec for k in _LEARNING_VS_RULE_KEYS):
        raise RunFolderError(f"{path}: learning_vs_rule must hold {list(_LEARNING_VS_RULE_KEYS)}")
    if len(rec["rule_agreement"]) != n_seeds or len(rec["learned_only"]) != n_seeds:
        raise RunFolderError(
            f"{path}: learning_vs_rule lists another number of seeds than 'seeds' ({n_seeds})"
        )
    return LearningVsRule.from_json(rec)
