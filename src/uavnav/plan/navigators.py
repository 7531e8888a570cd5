"""The navigators that do not learn, for maps the drone has never seen.

A navigator decides one move at a time from a :class:`View`: what the drone knows (its belief
of every cell, its ESTIMATED cell, the goal), never the true map. Four references:

- ``dstar-lite``: D* Lite on the belief, unknown cells taken as free, repaired after each scan;
- ``replan-astar``: A* from scratch on the same belief after each scan (D* Lite's cost twin);
- ``rule``: the learning-free rule of the known-map report, on the belief: step to the valid
  neighbour (inside the grid, not believed occupied) nearest the goal;
- ``oracle``: A* on the TRUE map, flown open loop from the start (the MDP is deterministic, so
  drift does not deflect it). It is the lower bound every other row is divided by, and the one
  navigator that is handed the true map.

The learned navigators of the next issue implement the same :class:`Navigator` protocol. A
navigator that keeps a path (the two replanners) also says which: :func:`planned_cells`, what a
receding-horizon flight smooths its next segment through.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple, Protocol, get_args

import numpy as np

from uavnav.errors import ConfigError
from uavnav.maps.grid import MOVES, GridMap
from uavnav.plan.astar import astar
from uavnav.plan.dstar_lite import DStarLite
from uavnav.plan.replan import Replan, replan_astar

#: The navigators of this module, as ``uavnav navigate --policy`` names them.
ReferenceName = Literal["dstar-lite", "replan-astar", "mdp-planning", "rule", "oracle"]
REFERENCE_NAMES: tuple[str, ...] = get_args(ReferenceName)


class View(NamedTuple):
    """All a navigator may read at one decision."""

    blocked: np.ndarray
    """bool (R, C, A): cells believed occupied (unknown cells are not)."""
    known: np.ndarray
    """bool (R, C, A): cells some scan has updated."""
    cell: tuple[int, int, int]
    """The cell the drone believes it is in (its estimated pose, rounded to the grid)."""
    goal: tuple[int, int, int]
    """The goal cell."""


class Decision(NamedTuple):
    """One move and what it took."""

    action: int
    """Index into :data:`~uavnav.maps.grid.MOVES`; −1 when the navigator sees no way on."""
    replanned: bool
    """The plan changed: the new path is not the rest of the previous one."""
    expansions: int
    """Vertices the search expanded for this decision (0 for the rule and the oracle)."""


class Navigator(Protocol):
    """Decides moves in a map it is learning as it flies."""

    name: str

    def reset(self, shape: tuple[int, int, int], goal: tuple[int, int, int]) -> None:
        """A new episode on a grid of ``shape`` towards ``goal``."""

    def decide(self, view: View) -> Decision:
        """The next move from what the drone knows now."""


def action_to(cell: tuple[int, ...], target: tuple[int, ...]) -> int:
    """The action whose move goes from ``cell`` to the face neighbour ``target``."""
    delta = np.asarray(target) - np.asarray(cell)
    hits = np.flatnonzero(np.all(delta == MOVES, axis=1))
    if len(hits) != 1:
        raise ValueError(f"{target} is not a face neighbour of {cell}")
    return int(hits[0])


@dataclass
class _PathFollower:
    """Shared by the two replanners: turn a path into a move and tell whether it changed."""

    previous: np.ndarray | None = None

    def decision(self, plan: Replan, cell: tuple[int, int, int]) -> Decision:
        path = plan.path
        unchanged = (
            self.previous is not None
            and len(self.previous) == len(path) + 1
            and np.array_equal(self.previous[1:], path)
        )
        replanned = self.previous is not None and not unchanged
        self.previous = path
        step = plan.next_cell
        action = -1 if step is None else action_to(cell, step)
        return Decision(action, replanned, plan.expansions)


def planned_cells(navigator: object) -> np.ndarray | None:
    """int (K, 3) the path of the navigator's last decision, from the cell it decided in (its
    estimated cell) to the goal; None for a navigator that keeps no path (the rule, the oracle,
    a learner) or before its first decision."""
    plan = getattr(navigator, "plan", None)
    return None if plan is None else np.asarray(plan)


class DStarLiteNavigator:
    """D* Lite (Koenig & Likhachev 2002) on the belief, unknown = free."""

    name = "dstar-lite"

    def reset(self, shape: tuple[int, int, int], goal: tuple[int, int, int]) -> None:
        self._goal = goal
        self._search: DStarLite | None = None
        self._seen: np.ndarray | None = None
        self._follow = _PathFollower()

    def decide(self, view: View) -> Decision:
        if self._search is None or self._seen is None:
            self._search = DStarLite(view.blocked, view.cell, self._goal)
        else:
            changed = np.argwhere(view.blocked != self._seen)
            if len(changed):
                self._search.update_cells(changed, view.blocked[tuple(changed.T)])
        self._seen = view.blocked.copy()
        return self._follow.decision(self._search.plan(view.cell), view.cell)

    @property
    def plan(self) -> np.ndarray | None:
        """The path of the last decision (see :func:`planned_cells`)."""
        return self._follow.previous


class ReplanAStarNavigator:
    """A* from scratch on the belief at every decision, unknown = free."""

    name = "replan-astar"

    def reset(self, shape: tuple[int, int, int], goal: tuple[int, int, int]) -> None:
        self._goal = goal
        self._follow = _PathFollower()

    def decide(self, view: View) -> Decision:
        return self._follow.decision(replan_astar(view.blocked, view.cell, self._goal), view.cell)

    @property
    def plan(self) -> np.ndarray | None:
        """The path of the last decision (see :func:`planned_cells`)."""
        return self._follow.previous


class RuleNavigator:
    """Step to the valid neighbour nearest the goal (Euclidean; the first in MOVES on ties)."""

    name = "rule"

    def reset(self, shape: tuple[int, int, int], goal: tuple[int, int, int]) -> None:
        self._shape = np.asarray(shape)
        self._goal = np.asarray(goal)

    def decide(self, view: View) -> Decision:
        nxt = np.asarray(view.cell) + MOVES
        inside = np.all((nxt >= 0) & (nxt < self._shape), axis=1)
        clipped = np.clip(nxt, 0, self._shape - 1)
        valid = inside & ~view.blocked[tuple(clipped.T)]
        if not valid.any():
            return Decision(-1, False, 0)
        distance = np.where(valid, np.linalg.norm(nxt - self._goal, axis=1), math.inf)
        return Decision(int(np.argmin(distance)), False, 0)


class OracleNavigator:
    """A* on the TRUE map, flown open loop: the lower bound of every other row."""

    name = "oracle"

    def __init__(self, grid: GridMap) -> None:
        cells = astar(grid).cells
        self._actions = [action_to(tuple(a), tuple(b)) for a, b in itertools.pairwise(cells)]

    def reset(self, shape: tuple[int, int, int], goal: tuple[int, int, int]) -> None:
        self._next = 0

    def decide(self, view: View) -> Decision:
        if self._next >= len(self._actions):
            return Decision(-1, False, 0)
        self._next += 1
        return Decision(self._actions[self._next - 1], False, 0)


class MDPPlanningNavigator:
    """Value iteration on the belief with the MDP's own rewards (+100 goal, −100 obstacle, −1 a
    step; unknown cells as free ones, D* Lite's assumption), nothing learned: what the planner
    on a belief (:mod:`uavnav.learn.belief_planner`) starts from with ``plan_init=mdp``, so a
    learned planner's row says what its updates added. γ is LearnerConfig's default; the sweeps
    twice the grid's R + C + A, so every cell a detour reaches gets a value."""

    name = "mdp-planning"

    def __init__(self, params: Any = None, unknown_beyond: bool = True) -> None:
        """``params`` (PlannerParams of the belief's four channels) replaces the MDP's own, and
        ``unknown_beyond`` is :func:`~uavnav.learn.belief_planner.belief_q`'s: for probes of
        hand-set terms (``bench/unknown_cell_rules.py``); the reference takes neither."""
        import jax
        import jax.numpy as jnp

        from uavnav.learn.belief_planner import belief_q
        from uavnav.learn.config import LearnerConfig
        from uavnav.learn.planner import BELIEF_CHANNELS, PlanSpec, mdp_params, reward_unit
        from uavnav.mdp.core import MDPConfig

        mdp = MDPConfig()
        if params is None:
            params = mdp_params(mdp, channels=BELIEF_CHANNELS)  # an unknown cell as a free one
        gamma, stays, unit = LearnerConfig().gamma, mdp.out_of_grid == "stay", reward_unit(mdp)

        def act(blocked: Any, known: Any, cell: Any, goal: Any, sweeps: int) -> Any:
            spec = PlanSpec(gamma, sweeps, stays, unit)
            q = belief_q(params, blocked, known, goal, cell, spec, unknown_beyond)
            return jnp.argmax(q)

        self._act = jax.jit(act, static_argnums=4)

    def reset(self, shape: tuple[int, int, int], goal: tuple[int, int, int]) -> None:
        import jax.numpy as jnp

        self._goal = jnp.asarray(goal, jnp.int32)
        self._sweeps = 2 * sum(shape)
        empty = jnp.zeros(shape, bool)  # compile now: the first decision's time is its own
        self._act(empty, empty, jnp.zeros(3, jnp.int32), self._goal, self._sweeps)

    def decide(self, view: View) -> Decision:
        import jax.numpy as jnp

        cell = jnp.asarray(view.cell, jnp.int32)
        action = self._act(view.blocked, view.known, cell, self._goal, self._sweeps)
        return Decision(int(action), False, 0)


def reference_navigator(name: str, grid: GridMap) -> Navigator:
    """The navigator ``name`` (one of :data:`REFERENCE_NAMES`); only the oracle reads ``grid``."""
    if name == "dstar-lite":
        return DStarLiteNavigator()
    if name == "replan-astar":
        return ReplanAStarNavigator()
    if name == "mdp-planning":
        return MDPPlanningNavigator()
    if name == "rule":
        return RuleNavigator()
    if name == "oracle":
        return OracleNavigator(grid)
    raise ConfigError(
        f"--policy {name!r} is not a navigator: give one of {', '.join(REFERENCE_NAMES)} or a "
        "run folder trained with a sensor"
    )
