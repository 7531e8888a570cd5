"""Reports tell the learning from the rule: the rule's own roll-outs in references.json, and per
tie-break learner its agreement with the rule, the network alone (δ = 0) and the claim line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from uavnav.jobs.compare import references
from uavnav.maps.grid import GridMap
from uavnav.records.references_file import RolloutReference
from uavnav.report.report import learning_table
from uavnav.report.summary import summarize

from .synthetic_run import follow, greedy_actions, tiny_map, write_run


def cup_map() -> GridMap:
    """One altitude; a U of walls opening towards the start sits on the straight line to the
    goal, so the nearest-valid-neighbour rule walks in and oscillates at its bottom."""
    occ = np.zeros((7, 8, 1), dtype=bool)
    occ[2, 2:5, 0] = True
    occ[4, 2:5, 0] = True
    occ[2:5, 4, 0] = True
    return GridMap(occ, start=(3, 0, 0), goal=(3, 7, 0), name="cup")


def test_the_rule_fails_in_a_cup_and_a_star_does_not() -> None:
    refs = references(cup_map())
    assert refs.astar.steps == 11  # 7 along the row, 2 out to row 1 or 5 and 2 back
    assert refs.rule == RolloutReference(success=False, steps=100, outcome="timeout")
    assert refs.rule_memory is not None
    assert refs.rule_memory.success  # the memory walks it out of the cup
    assert refs.rule_memory.steps > refs.astar.steps


def test_on_open_ground_the_rule_is_a_shortest_path() -> None:
    grid = GridMap(np.zeros((4, 5, 3), dtype=bool), start=(0, 0, 0), goal=(3, 4, 2), name="open")
    rule = references(grid).rule
    assert rule is not None and rule.cells is not None
    cells = rule.cells
    assert rule.success and rule.steps == 3 + 4 + 2
    assert np.all(np.abs(np.diff(cells, axis=0)).sum(axis=1) == 1)  # unit moves
    assert tuple(cells[0]) == grid.start and tuple(cells[-1]) == grid.goal
    assert rule.length == pytest.approx(np.linalg.norm([3, 4, 2]))  # pruned to one segment


def _with_rule(root: Path, rule_arrives: bool, agreement: float) -> Path:
    grid = tiny_map()
    path = follow(grid, greedy_actions(grid))
    refs = json.loads((root / "references.json").read_text())
    refs["rule"] = (
        {"success": True, "steps": len(path) - 1, "outcome": "goal", "cells": path, "length": 5.0}
        if rule_arrives
        else {"success": False, "steps": 100, "outcome": "timeout"}
    )
    refs["rule_memory"] = {"success": False, "steps": 100, "outcome": "timeout"}
    (root / "references.json").write_text(json.dumps(refs))
    ev_path = root / "train" / "proposed" / "eval.json"
    ev = json.loads(ev_path.read_text())
    ev["learning_vs_rule"] = {
        "tiebreak_delta": 1.0,
        "rule_agreement": [agreement, agreement],
        "learned_only": [
            {"seed": 0, "success": True, "steps": len(path) - 1},
            {"seed": 1, "success": False, "steps": 100},
        ],
        "delta_probe": [
            {"delta": d, "seeds": [{"seed": s, "success": True, "steps": 9} for s in (0, 1)]}
            for d in (0.0, 20.0)
        ],
    }
    ev_path.write_text(json.dumps(ev))
    return root


def test_a_path_that_is_the_rules_is_called_so(tmp_path: Path) -> None:
    root = _with_rule(write_run(tmp_path / "run"), rule_arrives=True, agreement=1.0)
    summary = summarize(root)
    prop = summary.learners["proposed"]
    assert prop.same_path_as_rule is not None and prop.same_path_as_rule.values == (1.0, 1.0)
    assert prop.learned_only_success is not None
    assert prop.learned_only_success.values == (1.0, 0.0)
    assert prop.learned_only_steps is not None and prop.learned_only_steps.values[1] is None
    assert [p.greedy_success for p in prop.delta_probe or ()] == [1.0, 1.0]
    claim = summary.claims[-1]
    assert "learned, not the learning-free rule" in claim.claim
    assert claim.verdict == "disagrees" and "2 of 2 proposed seeds" in claim.text
    assert summary.references.rule is not None and summary.references.rule.success is True
    dqn = summary.learners["dqn"]
    assert dqn.rule_agreement is None and "rule_agreement" not in dqn.to_json()
    table = "\n".join(learning_table(summary))
    assert "| rule only | yes |" in table and "| **proposed** (δ 1) |" in table
    assert "| 2/2 |" in table  # same path as the rule, seeds


def test_where_the_rule_never_arrives_the_path_is_learned(tmp_path: Path) -> None:
    root = _with_rule(write_run(tmp_path / "run"), rule_arrives=False, agreement=0.5)
    summary = summarize(root)
    same = summary.learners["proposed"].same_path_as_rule
    assert same is not None and same.values == (0.0, 0.0)
    claim = summary.claims[-1]
    assert claim.verdict == "agrees" and "never arrives" in claim.text
    assert "50 % of proposed's greedy moves" in claim.text


def test_an_older_run_without_the_rule_is_inconclusive(tmp_path: Path) -> None:
    summary = summarize(write_run(tmp_path / "run"))
    assert summary.claims[-1].verdict == "inconclusive"
    assert "older uavnav" in learning_table(summary)[0]


def test_the_paper_length_claim_compares_only_the_papers_learners(tmp_path: Path) -> None:
    root = write_run(tmp_path / "run", learners=("dqn-er", "proposed", "proposed-plus"), fail=())
    claim = next(c for c in summarize(root).claims if "shortest path" in c.claim)
    assert "dqn-er" in claim.text and "proposed-plus" not in claim.text
