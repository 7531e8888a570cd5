"""The report's numbers, as one JSON-ready document: what ``summary.json`` holds.

:func:`summarize` returns (and ``build_report`` writes as ``summary.json``) every number the
report prints: the settings it was computed with, the definitions, the references (value
iteration on the MDP's own rewards among them), each learner's estimates
(:mod:`uavnav.report.learner_estimates`) and card (:mod:`uavnav.learn.card`, from its
``config.yaml``), proposed against the others and the paper's claims checked
(:mod:`uavnav.report.paper_claims`), so that each can be recomputed from the run folder alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from uavnav.learn.card import learner_card
from uavnav.report.config import ReportConfig
from uavnav.report.learner_estimates import DEFINITIONS, compare_proposed, summarize_learner
from uavnav.report.load_run import load_run
from uavnav.report.paper_claims import check_claims, planning_claims
from uavnav.report.run_data import RunData
from uavnav.report.unknown_map import summarize_rows

#: What summary.json keeps of references.json's ``mdp_planning``.
PLANNING_FIELDS = ("success", "steps", "outcome", "length", "gamma", "sweeps", "converged")


def summarize_run(run: RunData, config: ReportConfig | None = None) -> dict[str, Any]:
    """The report's table, comparisons and claim checks for a loaded run (JSON-ready)."""
    config = config or ReportConfig()
    learners = {name: summarize_learner(run, lr, config) for name, lr in run.learners.items()}
    for name, lr in run.learners.items():
        card = None if lr.config is None else learner_card(lr.config, run.grid.shape).to_json()
        learners[name]["card"] = card
    planning = run.mdp_planning
    return {
        "run_dir": str(run.root),
        "map": run.grid.describe(),
        "settings": {
            "success_window": config.success_window,
            "confidence": config.confidence,
            "resamples": config.resamples,
            "bootstrap_seed": config.bootstrap_seed,
            "interval": "percentile bootstrap over seeds (stratified by task; one task)",
        },
        "definitions": DEFINITIONS,
        "references": {
            **{k: {"steps": r.steps, "length": r.length} for k, r in run.references.items()},
            **{
                k: {f: getattr(r, f) for f in ("success", "steps", "outcome", "length")}
                for k, r in run.rule.items()
            },
            **(
                {}
                if planning is None
                else {"mdp_planning": {f: getattr(planning, f) for f in PLANNING_FIELDS}}
            ),
        },
        "learners": learners,
        "unknown_map": summarize_rows(run.unknown_map, list(run.learners), config),
        "missing": list(run.missing),
        "missing_reasons": dict(run.missing),
        "proposed_vs": compare_proposed(learners, config),
        "claims": [*check_claims(run, learners), *planning_claims(run, learners)],
    }


def summarize(run_dir: str | Path, config: ReportConfig | None = None) -> dict[str, Any]:
    """Load the run folder ``run_dir`` and compute every number of its report."""
    return summarize_run(load_run(run_dir), config)
