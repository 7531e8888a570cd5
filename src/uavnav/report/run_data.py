"""The typed records a finished compare run folder yields: what the report draws and counts.

These are plain frozen dataclasses, with no reading in them, so that figures, the viewer, the
animation and the summary depend only on what a run holds, not on how its files are parsed
(:mod:`uavnav.records` and :mod:`uavnav.report.read_files` parse each file,
:mod:`uavnav.report.load_run` the folder). A seed's greedy roll-out is ``eval.json``'s own
record (:class:`~uavnav.records.eval_file.GreedyEval`), a reference ``references.json``'s
(:mod:`uavnav.records.references_file`), a flown path ``flight/<variant>.json``'s
(:class:`~uavnav.records.flight_file.FlightRecord`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavnav.learn.config import TrainConfig
from uavnav.maps import GridMap
from uavnav.records.eval_file import GreedyEval, LearningVsRule
from uavnav.records.flight_file import FlightRecord
from uavnav.records.navigate_file import NavigateFile
from uavnav.records.references_file import (
    MdpPlanningReference,
    PlannerReference,
    RolloutReference,
)

#: The numeric per-episode curves of ``metrics.csv``.
CURVES: tuple[str, ...] = ("reward", "steps", "loss", "epsilon", "success_rate", "mean_q")


@dataclass(frozen=True)
class SeedMetrics:
    """One seed's training log: every column of ``metrics.csv`` as an array over episodes."""

    seed: int
    episode: np.ndarray
    """Episode labels as written, sorted ascending (int)."""
    columns: dict[str, np.ndarray]
    """``reward, steps, loss, epsilon, success, success_rate, mean_q`` (float, NaN kept)."""

    @property
    def n_episodes(self) -> int:
        """Episodes this seed logged (a finished run: the same for every seed)."""
        return len(self.episode)


@dataclass(frozen=True)
class LearnerRun:
    """Everything one learner left in the run folder."""

    name: str
    metrics: dict[int, SeedMetrics]
    evals: dict[int, GreedyEval]
    flights: list[FlightRecord]
    learning_vs_rule: LearningVsRule | None = None
    """``eval.json``'s ``learning_vs_rule`` for a tie-break learner (rule agreement, the network
    alone at δ = 0, the δ probe); None for other learners and runs written before it existed."""
    config: TrainConfig | None = None
    """The learner's resolved ``config.yaml`` (what its card is built from)."""

    @property
    def seeds(self) -> list[int]:
        """The learner's seeds, ascending: the order of every per-seed list in the report."""
        return sorted(self.metrics)

    def representative_seed(self) -> int:
        """The seed drawn in single-seed views: the first that flew, else the first evaluated."""
        flown = sorted({f.seed for f in self.flights})
        if flown:
            return flown[0]
        ok = sorted(s for s, e in self.evals.items() if e.success)
        return ok[0] if ok else sorted(self.evals)[0]

    def flight(self, seed: int) -> FlightRecord | None:
        """The seed's flight; None when its greedy path never reached the goal (nothing flown)."""
        return next((f for f in self.flights if f.seed == seed), None)


@dataclass(frozen=True)
class RunData:
    """A compare run, validated: the learners trained to the end, and those that are not."""

    root: Path
    grid: GridMap
    manifest: dict[str, Any]
    config: dict[str, Any]
    config_text: str
    references: dict[str, PlannerReference]
    """``references.json``'s ``astar`` and ``anyangle``."""
    learners: dict[str, LearnerRun]
    rule: dict[str, RolloutReference] = field(default_factory=dict)
    """``references.json``'s ``rule`` and ``rule_memory``: the learning-free rule's greedy
    roll-out (``success``, ``steps``, ``outcome``; ``length`` and ``waypoints`` when it arrives)
    without and with the visit memory. Empty for runs written before they were recorded."""
    mdp_planning: MdpPlanningReference | None = None
    """``references.json``'s ``mdp_planning``: value iteration on the MDP's own rewards, nothing
    learned, rolled out greedily (``success``, ``steps``, ``outcome``, ``gamma``, …). None for
    runs written before it was recorded."""
    unknown_map: dict[str, NavigateFile] = field(default_factory=dict)
    """``navigate/NAME.json`` of a run with a sensor (:mod:`uavnav.jobs.compare_unknown`): every
    learner and reference flown through it, in navigate.json's format. Empty without one."""
    missing: dict[str, str] = field(default_factory=dict)
    """Learners the run lists (manifest ``variants``) or began, but that have no ``eval.json``
    (or were never flown), with why: name → ``"not trained to the end (40 of 100 episodes)"``.
    The report shows them and leaves them out of every table, figure and claim."""
