"""Every per-learner number of the report: estimates over seeds, with the values behind them.

Each number is an :class:`~uavnav.records.summary_file.Estimate`: the seeds, the per-seed values
and their IQM and mean, each with a bootstrap interval
(:func:`~uavnav.report.stats.interval_estimate`, the config's resamples and confidence, a fresh
Generator seeded with ``bootstrap_seed``), so that it can be recomputed from
``metrics.csv``, ``eval.json`` and ``flight/<variant>.json`` alone; a learner's numbers are one
:class:`~uavnav.records.summary_file.LearnerSummary`. What each number means is
:data:`DEFINITIONS`; :func:`compare_proposed` sets the proposed learner against each other.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uavnav.records.flight_file import FlightRecord
from uavnav.records.summary_file import (
    NO_DATA,
    DeltaProbeSummary,
    Estimate,
    FlightSafety,
    FullSuccess,
    LearnerSummary,
    ProposedVs,
)
from uavnav.report import stats
from uavnav.report.config import ReportConfig
from uavnav.report.run_data import LearnerRun, RunData

DEFINITIONS: dict[str, str] = {
    "episodes_to_full_success": "episodes trained until the last W episodes (W = window) all "
    "succeeded, per seed (metrics.csv `success`); null when never",
    "final_success_rate": "mean of `success` over each seed's last W episodes",
    "final_return": "mean of `reward` (unshaped return) over each seed's last W episodes",
    "greedy_success": "1 when the seed's greedy roll-out (eval.json) reached the goal, else 0",
    "greedy_steps": "steps of the greedy roll-out, for seeds that reached the goal",
    "planned_length_cells": "length of the pruned waypoint path (flight json "
    "`planned_length_cells`), grid units",
    "flown_length_cells": "length of the flown polyline (flight json `flown`, metres), "
    "measured in grid units: sum of |Δ((p − origin) / cell_size)|",
    "tracking_rmse_m": "flight json `rmse_m`, metres",
    "tracking_max_error_m": "flight json `max_error_m`: the largest distance between flown and "
    "reference position, metres",
    "min_clearance_m": "flight json `min_clearance_m`: closest approach of the flown samples "
    "(control rate) to any obstacle cell (a box), metres; `below_clearance` when under the "
    "configured flight clearance (`clearance_m`) or outside the map",
    "rule_agreement": "share of a tie-break learner's greedy moves (at its own δ) that equal the "
    "learning-free rule's: step to the valid neighbour nearest the goal (eval.json "
    "`learning_vs_rule`)",
    "learned_only_success": "1 when the seed's greedy roll-out at δ = 0 (the network's argmax "
    "alone, no tie-break) reached the goal",
    "learned_only_steps": "steps of that roll-out, for seeds that reached the goal",
    "same_path_as_rule": "1 when the seed's greedy path is cell for cell the rule's own path",
}

_HIGHER_IS_BETTER = {"final_return": True, "flown_length_cells": False}


def flown_length_cells(flight: FlightRecord, cell_size: tuple[float, float, float]) -> float:
    """Length of the flown polyline in grid units (per-axis division by the cell size)."""
    pts = flight.flown / np.asarray(cell_size)
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def _metric(seeds: list[int], values: list[float], config: ReportConfig) -> Estimate:
    kw = dict(resamples=config.resamples, confidence=config.confidence, seed=config.bootstrap_seed)
    arr = np.array(values, dtype=float)
    return Estimate(
        seeds=tuple(seeds),
        values=tuple(None if math.isnan(v) else float(v) for v in arr),
        iqm=stats.interval_estimate(arr, "iqm", **kw).as_interval(),
        mean=stats.interval_estimate(arr, "mean", **kw).as_interval(),
    )


def _full_success(seeds: list[int], to_full: list[float], config: ReportConfig) -> FullSuccess:
    """Episodes to a full window of successes; no IQM or mean when a seed never got there."""
    full = _metric(seeds, to_full, config)
    reached = sum(not math.isnan(v) for v in to_full)
    censored = reached < len(seeds)  # a censored seed: no honest IQM over all seeds
    iqm, mean = (NO_DATA, NO_DATA) if censored else (full.iqm, full.mean)
    return FullSuccess(full.seeds, full.values, iqm, mean, reached=reached, of=len(seeds))


def summarize_learner(run: RunData, learner: LearnerRun, config: ReportConfig) -> LearnerSummary:
    """Every per-learner number of the report, with the per-seed values behind it."""
    seeds = learner.seeds
    windows, to_full, final_rate, final_ret = [], [], [], []
    for seed in seeds:
        m = learner.metrics[seed]
        w = min(config.success_window, m.n_episodes)
        windows.append(w)
        success = m.columns["success"]
        reached = stats.episodes_to_full_success(success, w)
        to_full.append(math.nan if reached is None else float(reached))
        final_rate.append(float(np.mean(success[-w:])))
        final_ret.append(float(np.nanmean(m.columns["reward"][-w:])))
    eval_seeds = sorted(learner.evals)
    ok = [learner.evals[s].success for s in eval_seeds]
    greedy_steps = [
        float(learner.evals[s].steps) if learner.evals[s].success else math.nan for s in eval_seeds
    ]
    flights = sorted(learner.flights, key=lambda f: f.seed)
    flight_seeds = [f.seed for f in flights]
    steps = _metric(eval_seeds, greedy_steps, config)
    astar, anyangle = run.references["astar"], run.references["anyangle"]
    flown = _metric(
        flight_seeds, [flown_length_cells(f, run.grid.cell_size) for f in flights], config
    )
    tied = {} if learner.learning_vs_rule is None else learning_vs_rule(run, learner, config)
    return LearnerSummary(
        seeds=tuple(seeds),
        episodes=tuple(learner.metrics[s].n_episodes for s in seeds),
        window=tuple(windows),
        episodes_to_full_success=_full_success(seeds, to_full, config),
        final_success_rate=_metric(seeds, final_rate, config),
        final_return=_metric(seeds, final_ret, config),
        greedy_success=_metric(eval_seeds, [float(v) for v in ok], config),
        greedy_steps=steps,
        astar_steps=astar.steps,
        planned_length_cells=_metric(
            flight_seeds, [f.planned_length_cells for f in flights], config
        ),
        flown_length_cells=flown,
        anyangle_length=anyangle.length,
        tracking_rmse_m=_metric(flight_seeds, [f.rmse_m for f in flights], config),
        flight_safety=flight_safety(flights),
        **tied,
    )


def flight_safety(flights: list[FlightRecord]) -> tuple[FlightSafety, ...]:
    """Per flown seed: RMSE, max error, min clearance, the configured clearance and the marks
    (None where a flight record predates the field)."""
    return tuple(
        FlightSafety(
            seed=f.seed,
            rmse_m=f.rmse_m,
            max_error_m=f.max_error_m,
            min_clearance_m=f.min_clearance_m,
            clearance_m=f.clearance_m,
            below_clearance=f.below_clearance,
            collision=f.collision,
        )
        for f in flights
    )


def learning_vs_rule(run: RunData, learner: LearnerRun, config: ReportConfig) -> dict[str, Any]:
    """How much of a tie-break learner's result is learned: its agreement with the rule, the
    network alone (δ = 0), whether its path is the rule's, and its greedy success at each probed
    δ (same networks); the :class:`LearnerSummary` fields they fill, by name."""
    rec = learner.learning_vs_rule
    assert rec is not None  # only tie-break learners have one
    seeds = sorted(learner.evals)
    alone = {r.seed: r for r in rec.learned_only}
    rule = run.rule.get("rule")
    rule_cells = None if rule is None else rule.cells
    same = [
        float(rule_cells is not None and np.array_equal(learner.evals[s].path, rule_cells))
        for s in seeds
    ]
    return {
        "tiebreak_delta": rec.tiebreak_delta,
        "rule_agreement": _metric(seeds, [float(v) for v in rec.rule_agreement], config),
        "learned_only_success": _metric(seeds, [float(alone[s].success) for s in seeds], config),
        "learned_only_steps": _metric(
            seeds,
            [float(alone[s].steps) if alone[s].success else math.nan for s in seeds],
            config,
        ),
        "same_path_as_rule": _metric(seeds, same, config),
        "delta_probe": tuple(
            DeltaProbeSummary(
                delta=p.delta,
                greedy_success=sum(bool(r.success) for r in p.seeds) / len(p.seeds),
                greedy_steps=tuple(r.steps if r.success else None for r in p.seeds),
            )
            for p in rec.delta_probe
        ),
    }


def _values(entry: Estimate) -> np.ndarray:
    return np.array([math.nan if v is None else v for v in entry.values], dtype=float)


def compare_proposed(
    learners: dict[str, LearnerSummary], config: ReportConfig
) -> dict[str, ProposedVs]:
    """P(proposed better than each other learner) on final return and on flown path length."""
    if "proposed" not in learners:
        return {}
    kw = dict(resamples=config.resamples, confidence=config.confidence, seed=config.bootstrap_seed)
    out: dict[str, ProposedVs] = {}
    for name, entry in learners.items():
        if name == "proposed":
            continue
        p: dict[str, Any] = {}
        for metric, higher in _HIGHER_IS_BETTER.items():
            x = _values(getattr(learners["proposed"], metric))
            y = _values(getattr(entry, metric))
            sign = 1.0 if higher else -1.0
            p[metric] = stats.improvement_estimate(sign * x, sign * y, **kw).as_interval()
        out[name] = ProposedVs(**p)
    return out
