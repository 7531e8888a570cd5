"""What a navigator on the belief gains from rules about cells it has not seen, set by hand.

Not a timing: an upper-bound probe for issue #23 (a learned navigator that beats D* Lite). A
learned planner on the belief (:mod:`uavnav.learn.belief_planner`) can only learn numbers for
what an unknown or a believed-occupied cell pays; this script sets those numbers by hand and
flies the held-out maps of ``evaluate`` for a run trained with the lidar (the generalist's
distribution, 20×20×10; the lidar of ``GeneralistConfig`` with ``--noise`` and ``--dropout``;
map m draws noise seed m, as every row of ``evaluate`` does), beside D* Lite. If no setting of
the numbers a learner could reach does well, learning them cannot either.

Rows (``--rows``, any of):

- ``dstar-lite``, ``mdp-planning``: the references (unknown cells free);
- ``everywhere:R,K``: the planner with the MDP's rewards and an unknown cell (anywhere in the
  plan) paying ``R`` (in units of the goal's 100) and carrying on with the logit shifted by
  ``K`` (κ = σ(10·(2 + K)); K = 0: κ ≈ 1, K = −1.83: κ ≈ 0.85);
- ``next:R,K``: the same terms on the cells the six moves enter now only, unknown cells beyond
  free (``learner.plan_unknown = "next_move"``);
- ``visited+ROW``: ROW, with every cell the drone has stood in taken as free whatever the
  belief says (a memory: noisy hits at cell faces mark free cells occupied; see
  docs/unknown-maps.md).

Run: ``PYTHONPATH=src .venv/bin/python bench/unknown_cell_rules.py [--count 30] [--max-steps
400] [--rows dstar-lite next:-1,-4 visited+next:-1,-4]``. Prints one line a row: the episodes'
outcomes, steps over the oracle's on the ones that arrive, wall seconds.
"""

from __future__ import annotations

import argparse
import os
import time
from collections import Counter
from typing import Any

import jax.numpy as jnp
import numpy as np

from uavnav.config import load_config
from uavnav.config.convert import to_dict
from uavnav.jobs.navigate import NavigateConfig, World
from uavnav.learn.generalist import generalist_config
from uavnav.learn.planner import (
    BELIEF_CHANNELS,
    PlannerParams,
    mdp_params,
)
from uavnav.maps.held_out import HELD_OUT_SEED_BASE, held_out_maps
from uavnav.mdp.core import MDPConfig
from uavnav.plan.astar import astar
from uavnav.plan.navigators import (
    Decision,
    MDPPlanningNavigator,
    Navigator,
    View,
    reference_navigator,
)

UNKNOWN = 3  # the belief planner's unknown channel


def hand_set_planner(row: str, reward: float, logit: float, everywhere: bool) -> Navigator:
    """The mdp-planning reference with hand-set terms for an unknown cell."""
    base = mdp_params(MDPConfig(), channels=BELIEF_CHANNELS)
    kernel = base.kernel.at[0, 0, 0, UNKNOWN].set(jnp.asarray([reward, logit]))
    planner = MDPPlanningNavigator(PlannerParams(kernel, base.bias, base.stay), everywhere)
    planner.name = row
    return planner


class VisitedAreFree:
    """A navigator that takes every cell the drone has stood in as free."""

    def __init__(self, inner: Navigator) -> None:
        self.inner, self.name = inner, f"visited+{inner.name}"

    def reset(self, shape: tuple[int, int, int], goal: tuple[int, int, int]) -> None:
        self._stood = np.zeros(shape, bool)
        self.inner.reset(shape, goal)

    def decide(self, view: View) -> Decision:
        self._stood[view.cell] = True
        return self.inner.decide(view._replace(blocked=view.blocked & ~self._stood))


_PLANNERS: dict[str, Navigator] = {}


def navigator(row: str, grid: Any) -> Navigator:
    """The navigator a ``--rows`` entry names (a hand-set planner is jitted once a row)."""
    if row.startswith("visited+"):
        return VisitedAreFree(navigator(row.removeprefix("visited+"), grid))
    where, _, numbers = row.partition(":")
    if where in ("everywhere", "next"):
        if row not in _PLANNERS:
            reward, logit = (float(x) for x in numbers.split(","))
            _PLANNERS[row] = hand_set_planner(row, reward, logit, where == "everywhere")
        return _PLANNERS[row]
    return reference_navigator(row, grid)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=30)
    parser.add_argument("--max-steps", type=int, default=400)
    parser.add_argument("--noise", type=float, default=0.02)
    parser.add_argument("--dropout", type=float, default=0.05)
    parser.add_argument("--rows", nargs="+", default=["dstar-lite", "next:-1,-4"])
    args = parser.parse_args()
    sensed = generalist_config(
        overrides=[
            "train.sensor.kind=lidar",
            f"train.sensor.range_noise={args.noise}",
            f"train.sensor.dropout={args.dropout}",
            "train.observation.kind=belief_patch",
        ]
    )
    grids = held_out_maps(sensed.maps, args.count, HELD_OUT_SEED_BASE)
    trained = {k: to_dict(getattr(sensed.train, k)) for k in ("sensor", "belief", "mdp")}
    nav = load_config(NavigateConfig, None, [f"mdp.max_steps={args.max_steps}"], base=trained)
    world = World(grids[0], nav)
    oracle = [len(astar(g).cells) - 1 for g in grids]
    print(f"{args.count} held-out maps, max_steps {args.max_steps}, load {os.getloadavg()[0]:.1f}")
    for row in args.rows:
        start, outcomes, ratios = time.perf_counter(), Counter(), []
        for m, grid in enumerate(grids):
            episode, _ = world.on(grid).run(navigator(row, grid), m, oracle[m], None)
            record = episode.to_json()
            outcomes[record["outcome"]] += 1
            if record["outcome"] == "goal":
                ratios.append(record["steps"] / oracle[m])
        ratio = f"{np.mean(ratios):.2f}" if ratios else "–"
        print(
            f"{row:28s} {dict(sorted(outcomes.items()))}  steps/oracle {ratio}  "
            f"{time.perf_counter() - start:.0f} s",
            flush=True,
        )


if __name__ == "__main__":
    main()
