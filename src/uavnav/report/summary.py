"""The report's numbers, as one typed record: what ``summary.json`` holds.

:func:`summarize` returns (and ``build_report`` writes as ``summary.json``, through
:func:`uavnav.records.summary_file.write_summary`) every number the report prints: the settings
it was computed with, the definitions, the references (value iteration on the MDP's own rewards
among them), each learner's estimates (:mod:`uavnav.report.learner_estimates`) and card
(:mod:`uavnav.learn.card`, from its ``config.yaml``), proposed against the others and the
paper's claims checked (:mod:`uavnav.report.paper_claims`), so that each can be recomputed from
the run folder alone.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from uavnav.learn.card import learner_card
from uavnav.records.summary_file import (
    PlannerSummary,
    PlanningSummary,
    RolloutSummary,
    Summary,
    SummaryReferences,
    SummarySettings,
)
from uavnav.report.config import ReportConfig
from uavnav.report.learner_estimates import DEFINITIONS, compare_proposed, summarize_learner
from uavnav.report.load_run import load_run
from uavnav.report.paper_claims import check_claims, planning_claims, unknown_map_claims
from uavnav.report.run_data import RunData
from uavnav.report.unknown_map import summarize_rows

#: What summary.json keeps of references.json's roll-outs of the rule …
ROLLOUT_FIELDS = ("success", "steps", "outcome", "length")
#: … and of its ``mdp_planning``.
PLANNING_FIELDS = (*ROLLOUT_FIELDS, "gamma", "sweeps", "converged")


def summarize_run(run: RunData, config: ReportConfig | None = None) -> Summary:
    """The report's table, comparisons and claim checks for a loaded run."""
    config = config or ReportConfig()
    learners = {
        name: replace(
            summarize_learner(run, lr, config),
            card=None if lr.config is None else learner_card(lr.config, run.grid.shape),
        )
        for name, lr in run.learners.items()
    }
    unknown_map = summarize_rows(run.unknown_map, list(run.learners), config)
    return Summary(
        run_dir=str(run.root),
        map=run.grid.describe(),
        settings=SummarySettings(
            success_window=config.success_window,
            confidence=config.confidence,
            resamples=config.resamples,
            bootstrap_seed=config.bootstrap_seed,
            interval="percentile bootstrap over seeds (stratified by task; one task)",
        ),
        definitions=DEFINITIONS,
        references=summary_references(run),
        learners=learners,
        unknown_map=unknown_map,
        missing=tuple(run.missing),
        missing_reasons=dict(run.missing),
        proposed_vs=compare_proposed(learners, config),
        claims=(
            *check_claims(run, learners),
            *planning_claims(run, learners),
            *unknown_map_claims(unknown_map),
        ),
    )


def summary_references(run: RunData) -> SummaryReferences:
    """What summary.json keeps of the run's references.json."""
    planners = {k: PlannerSummary(r.steps, r.length) for k, r in run.references.items()}
    rules = {
        k: RolloutSummary(**{f: getattr(r, f) for f in ROLLOUT_FIELDS}) for k, r in run.rule.items()
    }
    plan = run.mdp_planning
    return SummaryReferences(
        **planners,
        **rules,
        mdp_planning=(
            None
            if plan is None
            else PlanningSummary(**{f: getattr(plan, f) for f in PLANNING_FIELDS})
        ),
    )


def summarize(run_dir: str | Path, config: ReportConfig | None = None) -> Summary:
    """Load the run folder ``run_dir`` and compute every number of its report."""
    return summarize_run(load_run(run_dir), config)
