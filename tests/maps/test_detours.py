"""Detour maps: A* reaches the goal, the nearest-neighbour rule does not."""

from __future__ import annotations

import pytest

from uavnav.errors import MapError
from uavnav.learn.bank import map_bank
from uavnav.learn.rollout import rule_rollouts
from uavnav.maps.detours import KINDS, detour, detour_family, detour_map, rule_arrives
from uavnav.maps.presets import paper, preset
from uavnav.mdp import core
from uavnav.mdp.core import MDPConfig
from uavnav.plan.astar import astar


def test_detour_preset_is_a_cup_the_rule_cannot_leave() -> None:
    grid = preset("detour")
    assert grid.shape == (12, 13, 4) and grid.name == "detour"
    assert astar(grid).steps == 19
    assert not rule_arrives(grid)
    assert rule_arrives(paper())  # the rule does fly the paper map


@pytest.mark.parametrize("seed", [0, 1])
def test_family_maps_are_reachable_and_defeat_the_rule(seed: int) -> None:
    maps = detour_family(seed)
    assert {g.name.split("-")[1] for g in maps} == set(KINDS)
    assert len({g.shape for g in maps}) > 1  # a few sizes
    for grid in maps:
        grid.require_reachable()
        assert astar(grid).steps > 0
        assert not rule_arrives(grid), grid.name


@pytest.mark.slow
def test_numpy_rule_agrees_with_rule_rollouts() -> None:
    """The generator's check is the learner package's rule (δ = ∞ tie-break) in numpy."""
    mdp = MDPConfig()
    for grid in [detour(), paper(), *detour_family(0, per_kind=1)]:
        outcome = int(rule_rollouts(map_bank(grid), mdp).outcome[0, 0])
        assert (outcome == core.OUTCOME_GOAL) == rule_arrives(grid, mdp.max_steps), grid.name


def test_family_is_reproducible_and_seeded() -> None:
    a, b = detour_map("cup", 3), detour_map("cup", 3)
    assert (a.occupancy == b.occupancy).all() and a.start == b.start
    other = [detour_map("cup", s) for s in range(4, 8)]
    assert any(
        (g.occupancy.shape != a.occupancy.shape) or (g.occupancy != a.occupancy).any()
        for g in other
    )
    with pytest.raises(MapError, match="unknown detour kind"):
        detour_map("maze", 0)
