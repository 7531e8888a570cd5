"""``summary.json``: every number a compare run's report prints, with the values behind it.

Computed by :func:`uavnav.report.summary.summarize_run` from the run folder alone, written by
``uavnav report`` (:func:`uavnav.report.build_report`) and read back by whoever recomputes a
number (the tests). Unlike the other file kinds it is written indented by two and without a
final newline, as it always was, so a rebuilt report leaves its bytes unchanged.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from uavnav.errors import RunFolderError
from uavnav.io import write_text
from uavnav.records.json_file import parse_whole, read_json

_SUMMARY_KEYS = (
    "run_dir",
    "map",
    "settings",
    "definitions",
    "references",
    "learners",
    "unknown_map",
    "missing",
    "missing_reasons",
    "proposed_vs",
    "claims",
)
#: The keys a tie-break learner's entry has beyond every learner's, in the written order.
LEARNING_VS_RULE_KEYS = (
    "tiebreak_delta",
    "rule_agreement",
    "learned_only_success",
    "learned_only_steps",
    "same_path_as_rule",
    "delta_probe",
)


def _need(rec: Any, keys: tuple[str, ...], where: str) -> dict[str, Any]:
    """``rec`` if it is an object with every one of ``keys``; else a RunFolderError."""
    if not isinstance(rec, dict):
        raise RunFolderError(f"{where} must be a JSON object")
    lacking = [k for k in keys if k not in rec]
    if lacking:
        raise RunFolderError(f"{where} lacks key(s) {lacking}")
    return rec


@dataclass(frozen=True)
class Interval:
    """A point estimate with its bootstrap confidence interval; all None without data."""

    value: float | None
    low: float | None
    high: float | None
    n: int
    """Number of runs (seeds) behind the estimate; 0 means no data."""

    def to_json(self) -> dict[str, Any]:
        return {"value": self.value, "low": self.low, "high": self.high, "n": self.n}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Interval:
        return cls(data["value"], data["low"], data["high"], data["n"])


#: The estimate of no data at all (a censored seed leaves no honest IQM).
NO_DATA = Interval(None, None, None, 0)


@dataclass(frozen=True)
class Estimate:
    """One per-learner number: the seeds, each seed's value (None where it has none) and their
    IQM and mean over seeds, each with its interval."""

    seeds: tuple[int, ...]
    values: tuple[float | None, ...]
    iqm: Interval
    mean: Interval

    def to_json(self) -> dict[str, Any]:
        return {
            "seeds": list(self.seeds),
            "values": list(self.values),
            "iqm": self.iqm.to_json(),
            "mean": self.mean.to_json(),
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Estimate:
        return cls(
            seeds=tuple(data["seeds"]),
            values=tuple(data["values"]),
            iqm=Interval.from_json(data["iqm"]),
            mean=Interval.from_json(data["mean"]),
        )


@dataclass(frozen=True)
class FullSuccess(Estimate):
    """Episodes to a full window of successes: an estimate (no IQM or mean when a seed never
    got there) and how many seeds got there."""

    reached: int
    of: int

    def to_json(self) -> dict[str, Any]:
        return {**super().to_json(), "reached": self.reached, "of": self.of}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FullSuccess:
        base = Estimate.from_json(data)
        return cls(base.seeds, base.values, base.iqm, base.mean, data["reached"], data["of"])


@dataclass(frozen=True)
class FlightSafety:
    """One flown seed's safety; None where its flight record predates the field."""

    seed: int
    rmse_m: float | None
    max_error_m: float | None
    min_clearance_m: float | None
    clearance_m: float | None
    """The configured flight clearance."""
    below_clearance: bool | None
    collision: bool | None

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FlightSafety:
        return cls(**{k: data[k] for k in cls.__dataclass_fields__})


@dataclass(frozen=True)
class DeltaProbeSummary:
    """The greedy roll-outs at one probed tie-break δ (the same networks)."""

    delta: float
    greedy_success: float
    """Share of the seeds that reached the goal."""
    greedy_steps: tuple[int | None, ...]
    """Per seed, its steps; None where it did not arrive."""

    def to_json(self) -> dict[str, Any]:
        return {
            "delta": self.delta,
            "greedy_success": self.greedy_success,
            "greedy_steps": list(self.greedy_steps),
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> DeltaProbeSummary:
        return cls(data["delta"], data["greedy_success"], tuple(data["greedy_steps"]))


@dataclass(frozen=True)
class LearnerCard:
    """What a learner is: its network, what it reads, how it learns, what is built in
    (:func:`uavnav.learn.card.learner_card` reads it off the learner's resolved config)."""

    variant: str
    """Preset the learner started from (its switches may have been changed since)."""
    network: str
    """The Q-network in words: MLP widths, or the planner's kernel and sweeps."""
    observation: str
    """What the network reads of a state."""
    replay: str
    """Experience source: none, uniform (capacity) or prioritized (α, β)."""
    l2: float
    """λ of the weight penalty (0: none)."""
    tiebreak_delta: float | None
    """δ of the paper's tie-break; None when the learner takes the plain argmax."""
    shaping: str | None
    """The shaping potential added to rewards; None without shaping."""
    exploring_starts: float | None
    """Share of training episodes that start at a random free cell; None when off."""
    extras: tuple[str, ...]
    """The other switches that are on (goal emphasis, double-DQN, …), in words."""
    built_in: tuple[str, ...]
    """What the learner is given rather than learns, one statement each."""
    learned_parameters: int
    """Numbers in the online network's parameter pytree: what training changes."""

    def to_json(self) -> dict[str, Any]:
        """The card as JSON-ready data (tuples as lists)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> LearnerCard:
        fields = {k: data[k] for k in cls.__dataclass_fields__}
        return cls(
            **{**fields, "extras": tuple(data["extras"]), "built_in": tuple(data["built_in"])}
        )


_ESTIMATES = ("final_success_rate", "final_return", "greedy_success", "greedy_steps")
_PATH_ESTIMATES = (*_ESTIMATES, "planned_length_cells", "flown_length_cells")
_LEARNER_KEYS = (
    "seeds",
    "episodes",
    "window",
    "episodes_to_full_success",
    *_ESTIMATES,
    "astar_steps",
    "planned_length_cells",
    "flown_length_cells",
    "anyangle_length",
    "tracking_rmse_m",
    "flight_safety",
    "card",
)


@dataclass(frozen=True)
class LearnerSummary:
    """Every number of one learner (definitions in ``Summary.definitions``). The learning-vs-rule
    fields are None for a learner without the tie-break (they are then not written)."""

    seeds: tuple[int, ...]
    episodes: tuple[int, ...]
    """Episodes each seed trained."""
    window: tuple[int, ...]
    """Each seed's success window: the configured one, or its episodes if fewer."""
    episodes_to_full_success: FullSuccess
    final_success_rate: Estimate
    final_return: Estimate
    greedy_success: Estimate
    greedy_steps: Estimate
    astar_steps: int
    planned_length_cells: Estimate
    flown_length_cells: Estimate
    anyangle_length: float
    tracking_rmse_m: Estimate
    flight_safety: tuple[FlightSafety, ...]
    card: LearnerCard | None = None
    """Built from the learner's ``config.yaml``; None where it has none."""
    tiebreak_delta: float | None = None
    """The learner's own δ (None also where its eval.json did not record it)."""
    rule_agreement: Estimate | None = None
    learned_only_success: Estimate | None = None
    learned_only_steps: Estimate | None = None
    same_path_as_rule: Estimate | None = None
    delta_probe: tuple[DeltaProbeSummary, ...] | None = None

    @property
    def has_learning_vs_rule(self) -> bool:
        """Whether the entry holds the learning-vs-rule numbers (a tie-break learner's)."""
        return self.rule_agreement is not None

    def to_json(self) -> dict[str, Any]:
        """The learner's entry of ``learners``, keys in the written order."""
        out: dict[str, Any] = {
            "seeds": list(self.seeds),
            "episodes": list(self.episodes),
            "window": list(self.window),
            "episodes_to_full_success": self.episodes_to_full_success.to_json(),
            **{k: getattr(self, k).to_json() for k in _ESTIMATES},
            "astar_steps": self.astar_steps,
            "planned_length_cells": self.planned_length_cells.to_json(),
            "flown_length_cells": self.flown_length_cells.to_json(),
            "anyangle_length": self.anyangle_length,
            "tracking_rmse_m": self.tracking_rmse_m.to_json(),
            "flight_safety": [f.to_json() for f in self.flight_safety],
        }
        if self.has_learning_vs_rule:
            out["tiebreak_delta"] = self.tiebreak_delta
            for key in LEARNING_VS_RULE_KEYS[1:-1]:
                out[key] = getattr(self, key).to_json()
            out["delta_probe"] = [p.to_json() for p in self.delta_probe or ()]
        out["card"] = None if self.card is None else self.card.to_json()
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any], where: str) -> LearnerSummary:
        _need(data, _LEARNER_KEYS, where)
        extra: dict[str, Any] = {}
        if "rule_agreement" in data:
            _need(data, LEARNING_VS_RULE_KEYS, where)
            extra = {k: Estimate.from_json(data[k]) for k in LEARNING_VS_RULE_KEYS[1:-1]}
            extra["tiebreak_delta"] = data["tiebreak_delta"]
            extra["delta_probe"] = tuple(
                DeltaProbeSummary.from_json(p) for p in data["delta_probe"]
            )
        card = data["card"]
        return cls(
            seeds=tuple(data["seeds"]),
            episodes=tuple(data["episodes"]),
            window=tuple(data["window"]),
            episodes_to_full_success=FullSuccess.from_json(data["episodes_to_full_success"]),
            **{k: Estimate.from_json(data[k]) for k in _PATH_ESTIMATES},
            astar_steps=data["astar_steps"],
            anyangle_length=data["anyangle_length"],
            tracking_rmse_m=Estimate.from_json(data["tracking_rmse_m"]),
            flight_safety=tuple(FlightSafety.from_json(f) for f in data["flight_safety"]),
            card=None if card is None else LearnerCard.from_json(card),
            **extra,
        )


@dataclass(frozen=True)
class MeanEstimate:
    """One number of a row on the map never seen: per-seed values (None where a seed has none)
    and their mean with its interval."""

    values: tuple[float | None, ...]
    mean: Interval

    def to_json(self) -> dict[str, Any]:
        return {"values": list(self.values), "mean": self.mean.to_json()}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> MeanEstimate:
        return cls(tuple(data["values"]), Interval.from_json(data["mean"]))


_ROW_ESTIMATES = ("success", "steps_over_oracle", "collisions", "replans")


@dataclass(frozen=True)
class UnknownMapRow:
    """One learner or reference flown through the sensor on the map never seen
    (:data:`uavnav.report.unknown_map.UNKNOWN_MAP_DEFINITIONS` says what each number is)."""

    learned: bool
    """A trained network's row (else a reference navigator's)."""
    seeds: tuple[int, ...]
    outcomes: tuple[str, ...]
    """Each seed's outcome: goal, obstacle or timeout."""
    success: MeanEstimate
    steps_over_oracle: MeanEstimate
    collisions: MeanEstimate
    replans: MeanEstimate
    decision_ms_mean: float | None
    decision_ms_max: float | None

    def to_json(self) -> dict[str, Any]:
        return {
            "learned": self.learned,
            "seeds": list(self.seeds),
            "outcomes": list(self.outcomes),
            **{k: getattr(self, k).to_json() for k in _ROW_ESTIMATES},
            "decision_ms_mean": self.decision_ms_mean,
            "decision_ms_max": self.decision_ms_max,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any], where: str) -> UnknownMapRow:
        _need(data, tuple(cls.__dataclass_fields__), where)
        return cls(
            learned=data["learned"],
            seeds=tuple(data["seeds"]),
            outcomes=tuple(data["outcomes"]),
            **{k: MeanEstimate.from_json(data[k]) for k in _ROW_ESTIMATES},
            decision_ms_mean=data["decision_ms_mean"],
            decision_ms_max=data["decision_ms_max"],
        )


@dataclass(frozen=True)
class ProposedVs:
    """P(proposed better than one other learner), with its interval."""

    final_return: Interval
    """P(higher final return)."""
    flown_length_cells: Interval
    """P(shorter flown path)."""

    def to_json(self) -> dict[str, Any]:
        return {
            "final_return": self.final_return.to_json(),
            "flown_length_cells": self.flown_length_cells.to_json(),
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ProposedVs:
        return cls(
            Interval.from_json(data["final_return"]),
            Interval.from_json(data["flown_length_cells"]),
        )


@dataclass(frozen=True)
class Claim:
    """One claim checked against the run: ``agrees``, ``disagrees`` or ``inconclusive``, and
    the sentence, built from the measured numbers, that says why."""

    claim: str
    verdict: str
    text: str

    def to_json(self) -> dict[str, Any]:
        return {"claim": self.claim, "verdict": self.verdict, "text": self.text}

    @classmethod
    def from_json(cls, data: dict[str, Any], where: str) -> Claim:
        _need(data, ("claim", "verdict", "text"), where)
        return cls(data["claim"], data["verdict"], data["text"])


@dataclass(frozen=True)
class PlannerSummary:
    """A planner's path (references.json's ``astar``, ``anyangle``): steps and length."""

    steps: int
    length: float
    """Length after waypoint pruning, grid units."""

    def to_json(self) -> dict[str, Any]:
        return {"steps": self.steps, "length": self.length}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> PlannerSummary:
        return cls(data["steps"], data["length"])


@dataclass(frozen=True)
class RolloutSummary:
    """A roll-out that learns nothing (references.json's ``rule``, ``rule_memory``)."""

    success: bool
    steps: int
    outcome: str | None
    length: float | None
    """Length of its pruned waypoints; None when it did not arrive."""

    def to_json(self) -> dict[str, Any]:
        return {
            "success": self.success,
            "steps": self.steps,
            "outcome": self.outcome,
            "length": self.length,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RolloutSummary:
        return cls(data["success"], data["steps"], data["outcome"], data["length"])


@dataclass(frozen=True)
class PlanningSummary(RolloutSummary):
    """Value iteration on the MDP's own rewards (references.json's ``mdp_planning``)."""

    gamma: float = 0.0
    sweeps: int | None = None
    converged: bool | None = None

    def to_json(self) -> dict[str, Any]:
        out = super().to_json()
        return {**out, "gamma": self.gamma, "sweeps": self.sweeps, "converged": self.converged}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> PlanningSummary:
        base = RolloutSummary.from_json(data)
        extra = {k: data[k] for k in ("gamma", "sweeps", "converged")}
        return cls(**asdict(base), **extra)


@dataclass(frozen=True)
class SummaryReferences:
    """What the learners are judged against; the roll-outs None where the run has none."""

    astar: PlannerSummary
    anyangle: PlannerSummary
    rule: RolloutSummary | None = None
    rule_memory: RolloutSummary | None = None
    mdp_planning: PlanningSummary | None = None

    def to_json(self) -> dict[str, Any]:
        found = {
            "astar": self.astar,
            "anyangle": self.anyangle,
            "rule": self.rule,
            "rule_memory": self.rule_memory,
            "mdp_planning": self.mdp_planning,
        }
        return {k: v.to_json() for k, v in found.items() if v is not None}

    @classmethod
    def from_json(cls, data: dict[str, Any], where: str) -> SummaryReferences:
        _need(data, ("astar", "anyangle"), where)
        rules = {k: RolloutSummary.from_json(data[k]) for k in ("rule", "rule_memory") if k in data}
        plan = data.get("mdp_planning")
        return cls(
            astar=PlannerSummary.from_json(data["astar"]),
            anyangle=PlannerSummary.from_json(data["anyangle"]),
            mdp_planning=None if plan is None else PlanningSummary.from_json(plan),
            **rules,
        )


@dataclass(frozen=True)
class SummarySettings:
    """What the report's estimates were computed with (:class:`uavnav.report.ReportConfig`)."""

    success_window: int
    confidence: float
    resamples: int
    bootstrap_seed: int
    interval: str
    """How the intervals are made, in words."""

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any], where: str) -> SummarySettings:
        keys = tuple(cls.__dataclass_fields__)
        return cls(**{k: v for k, v in _need(data, keys, where).items() if k in keys})


@dataclass(frozen=True)
class Summary:
    """All of ``summary.json``: every number of the report, in the written order."""

    run_dir: str
    map: dict[str, Any]
    """The map's description (:meth:`uavnav.maps.GridMap.describe`)."""
    settings: SummarySettings
    definitions: dict[str, str]
    """What each per-learner number means."""
    references: SummaryReferences
    learners: dict[str, LearnerSummary]
    """The finished learners, in the run's order."""
    unknown_map: dict[str, UnknownMapRow]
    """The rows on the map never seen (learners first, then the references); empty without a
    sensor."""
    missing: tuple[str, ...]
    """The learners the run lists but did not finish."""
    missing_reasons: dict[str, str]
    """Why each of them is missing."""
    proposed_vs: dict[str, ProposedVs]
    """Per other learner; empty when the run has no ``proposed``."""
    claims: tuple[Claim, ...]

    def to_json(self) -> dict[str, Any]:
        """The file's JSON object, keys in the written order."""
        return {
            "run_dir": self.run_dir,
            "map": self.map,
            "settings": self.settings.to_json(),
            "definitions": self.definitions,
            "references": self.references.to_json(),
            "learners": {k: v.to_json() for k, v in self.learners.items()},
            "unknown_map": {k: v.to_json() for k, v in self.unknown_map.items()},
            "missing": list(self.missing),
            "missing_reasons": self.missing_reasons,
            "proposed_vs": {k: v.to_json() for k, v in self.proposed_vs.items()},
            "claims": [c.to_json() for c in self.claims],
        }


def write_summary(path: Path, summary: Summary) -> Path:
    """Write ``summary`` as ``path`` (atomically; indented by two, no final newline)."""
    return write_text(path, json.dumps(summary.to_json(), indent=2))


def read_summary(path: Path) -> Summary:
    """Read and check ``summary.json``."""
    data = read_json(path, "report summary")
    return parse_whole(path, lambda: _parse(path, data))


def _parse(path: Path, data: Any) -> Summary:
    _need(data, _SUMMARY_KEYS, str(path))
    learners = _need(data["learners"], (), f"{path} learners")
    rows = _need(data["unknown_map"], (), f"{path} unknown_map")
    return Summary(
        run_dir=data["run_dir"],
        map=data["map"],
        settings=SummarySettings.from_json(data["settings"], f"{path} settings"),
        definitions=data["definitions"],
        references=SummaryReferences.from_json(data["references"], f"{path} references"),
        learners={
            k: LearnerSummary.from_json(v, f"{path} learners.{k}") for k, v in learners.items()
        },
        unknown_map={
            k: UnknownMapRow.from_json(v, f"{path} unknown_map.{k}") for k, v in rows.items()
        },
        missing=tuple(data["missing"]),
        missing_reasons=dict(data["missing_reasons"]),
        proposed_vs={k: ProposedVs.from_json(v) for k, v in data["proposed_vs"].items()},
        claims=tuple(
            Claim.from_json(c, f"{path} claims[{i}]") for i, c in enumerate(data["claims"])
        ),
    )
