"""The report says what each learner is (its card) and sets proposed-plus against planning on the
MDP's own rewards, with nothing learned."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from uavnav.errors import RunFolderError
from uavnav.records.summary_file import Summary, read_summary
from uavnav.report.load_run import load_run
from uavnav.report.paper_claims import NOTHING_ADDED
from uavnav.report.report import render_markdown
from uavnav.report.summary import summarize_run

from .synthetic_run import write_run


def report_of(root: Path) -> tuple[Summary, str]:
    run = load_run(root)
    summary = summarize_run(run)
    return summary, render_markdown(run, summary, [], [])


def test_summary_json_carries_each_learners_card(reported_run: Path) -> None:
    raw = json.loads((reported_run / "summary.json").read_text())
    assert isinstance(raw["learners"]["dqn"]["card"]["built_in"], list)
    summary = read_summary(reported_run / "summary.json")
    dqn, proposed = (summary.learners[n].card for n in ("dqn", "proposed"))
    assert dqn is not None and proposed is not None
    assert dqn.learned_parameters == 4806  # 3→64→64→6: the tiny map's coords
    assert dqn.network == "MLP 3→64→64→6 (ReLU)" and dqn.tiebreak_delta is None
    assert proposed.tiebreak_delta == 1.0
    assert set(proposed.built_in) > set(dqn.built_in)
    md = (reported_run / "report.md").read_text()
    assert "## What each learner is" in md
    row = next(line for line in md.splitlines() if line.startswith("| **proposed** | MLP"))
    assert "4,806" in row and "nearest-to-goal" in row and "prioritized (PER α 0.6" in row


def test_mdp_planning_is_a_reference_row(reported_run: Path) -> None:
    summary = read_summary(reported_run / "summary.json")
    plan = summary.references.mdp_planning
    assert plan is not None
    assert plan.success is True and plan.steps == summary.references.astar.steps
    md = (reported_run / "report.md").read_text()
    assert "| value iteration on the MDP's own rewards (γ 0.99) | yes |" in md
    assert f"value iteration on the MDP's own rewards (nothing learned) {plan.steps} steps" in md
    assert not any("proposed-plus" in c.claim for c in summary.claims)  # not in this run


def test_proposed_plus_no_better_than_planning_says_the_learning_added_nothing(tmp_path) -> None:
    root = write_run(tmp_path / "run", learners=("dqn", "proposed-plus"), fail=())
    summary, md = report_of(root)
    (check,) = [c for c in summary.claims if c.claim.startswith("proposed-plus")]
    assert check.verdict == "disagrees"
    assert check.text.endswith(f"{NOTHING_ADDED}.")
    assert "the learning added nothing on this map" in md
    card = summary.learners["proposed-plus"].card
    assert card is not None and card.learned_parameters == 9


def test_proposed_plus_that_arrives_where_planning_does_not_is_better(tmp_path) -> None:
    root = write_run(tmp_path / "run", learners=("dqn", "proposed-plus"), fail=())
    refs = json.loads((root / "references.json").read_text())
    refs["mdp_planning"] = {"success": False, "steps": 100, "outcome": "timeout", "gamma": 0.99}
    (root / "references.json").write_text(json.dumps(refs))
    summary, md = report_of(root)
    (check,) = [c for c in summary.claims if c.claim.startswith("proposed-plus")]
    assert check.verdict == "agrees" and NOTHING_ADDED not in md
    assert "never arrives (timeout after 100 steps)" in check.text


def test_a_run_without_mdp_planning_says_so(tmp_path) -> None:
    root = write_run(tmp_path / "run", learners=("proposed-plus",), fail=())
    refs = json.loads((root / "references.json").read_text())
    del refs["mdp_planning"]
    (root / "references.json").write_text(json.dumps(refs))
    summary, md = report_of(root)
    assert summary.references.mdp_planning is None
    assert "mdp_planning" not in summary.references.to_json()
    assert "did not record planning on the MDP's own rewards" in md
    (check,) = [c for c in summary.claims if c.claim.startswith("proposed-plus")]
    assert check.verdict == "inconclusive"


def test_the_card_follows_the_learners_config_not_its_name(tmp_path) -> None:
    """A dqn trained with --set learner.network=planner is a planner, and its card says so."""
    root = write_run(tmp_path / "run", learners=("dqn",), fail=())
    path = root / "train" / "dqn" / "config.yaml"
    config = yaml.safe_load(path.read_text())
    config["learner"]["network"] = "planner"
    path.write_text(yaml.safe_dump(config))
    summary, _ = report_of(root)
    card = summary.learners["dqn"].card
    assert card is not None and card.learned_parameters == 9
    assert any("six moves, as convolutions" in s for s in card.built_in)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, r"dqn/config\.yaml is missing"),
        ("variant: dqn\nepisodes: 30\n", r"dqn/config\.yaml lacks"),
        ("variant: dqn\nwhat: 1\n", r"dqn/config\.yaml.*what"),
    ],
)
def test_a_learner_config_that_cannot_make_a_card_is_refused(tmp_path, content, message) -> None:
    root = write_run(tmp_path / "run", learners=("dqn",), fail=())
    path = root / "train" / "dqn" / "config.yaml"
    if content is None:
        path.unlink()
    else:
        path.write_text(content)
    with pytest.raises(RunFolderError, match=message):
        load_run(root)
