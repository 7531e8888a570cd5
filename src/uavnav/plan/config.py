"""What ``uavnav plan`` runs: which classical planner, and how far it keeps from obstacles."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from uavnav.plan.line_of_sight import check_clearance

#: The classical planners: ``uavnav plan --planner`` and ``uavnav fly --path`` offer these.
PlannerName = Literal["astar", "anyangle"]


@dataclass(frozen=True)
class PlanConfig:
    """A reference path request; ``uavnav config plan`` prints it."""

    planner: PlannerName = "astar"
    """astar: an optimal 6-connected path; anyangle: the shortest straight segments."""
    clearance: float = 0.0
    """Keep cells and segments this far from obstacles (cells); 0 gives the true optimum."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "clearance", check_clearance(self.clearance))
