"""compare's references.json: the planners, the rule, and value iteration on the MDP's rewards."""

from __future__ import annotations

from uavnav.config import load_config
from uavnav.jobs.compare import CompareConfig, references, references_gamma
from uavnav.maps.detours import detour
from uavnav.mdp.core import MDPConfig


def test_mdp_planning_is_recorded_beside_astar() -> None:
    grid = detour()
    refs = references(grid, MDPConfig(), 0.95)
    plan = refs.mdp_planning
    assert plan is not None and plan.cells is not None and refs.rule is not None
    assert plan.success is True and plan.outcome == "goal"
    assert plan.steps == refs.astar.steps == 19
    assert plan.gamma == 0.95 and plan.converged is True
    assert tuple(plan.cells[0]) == grid.start and tuple(plan.cells[-1]) == grid.goal
    assert plan.length <= plan.grid_length
    assert refs.rule.success is False  # the map where the rule walks into the cup


def test_the_reference_discounts_as_proposed_plus_does() -> None:
    cfg = load_config(CompareConfig, None, ["proposed-plus.learner.gamma=0.9"])
    assert references_gamma(cfg) == 0.9
    only = load_config(CompareConfig, None, ["learner.gamma=0.8"], {"variants": ["dqn"]})
    assert references_gamma(only) == 0.8
