"""The report's rows on the map never seen: every learner and reference flown through the sensor.

Reads a compare run's ``navigate/NAME.json`` (:mod:`uavnav.jobs.compare_unknown`) and gives, per
row, the per-seed values and their mean with a bootstrap interval over seeds (the report's
resamples, confidence and seed): success, steps over the oracle's (successful seeds), collisions
with the TRUE map and replans; and the decision time's mean and max over every decision.
"""

from __future__ import annotations

import numpy as np

from uavnav.plan.navigators import REFERENCE_NAMES
from uavnav.records.navigate_file import NavigateFile
from uavnav.records.summary_file import MeanEstimate, UnknownMapRow
from uavnav.report import stats
from uavnav.report.config import ReportConfig

#: What each number of the unknown-map table means.
UNKNOWN_MAP_DEFINITIONS = {
    "success": "1 when the seed's episode through the sensor reached the goal",
    "steps_over_oracle": "its steps over the oracle's (A* on the true map), seeds that arrived",
    "collisions": "moves into an obstacle of the TRUE map in the seed's episode",
    "replans": "times the navigator searched again in the seed's episode (0 for a network)",
    "decision_ms": "wall time of one decision, mean and max over every decision of every seed",
}


def _estimate(values: list[float], config: ReportConfig) -> MeanEstimate:
    arr = np.asarray(values, dtype=float)
    return MeanEstimate(
        values=tuple(None if np.isnan(v) else float(v) for v in arr),
        mean=stats.interval_estimate(
            arr,
            "mean",
            resamples=config.resamples,
            confidence=config.confidence,
            seed=config.bootstrap_seed,
        ).as_interval(),
    )


def summarize_row(data: NavigateFile, config: ReportConfig) -> UnknownMapRow:
    """One row's numbers from its navigate.json record."""
    eps = data.episodes
    ratio = [e.steps_over_oracle if e.success else float("nan") for e in eps]
    means = [e.decision_ms.mean for e in eps if e.decision_ms.mean is not None]
    peaks = [e.decision_ms.max for e in eps if e.decision_ms.max is not None]
    return UnknownMapRow(
        learned=bool(data.learned or False),
        seeds=tuple(e.seed for e in eps),
        outcomes=tuple(e.outcome for e in eps),
        success=_estimate([float(e.success) for e in eps], config),
        steps_over_oracle=_estimate(ratio, config),
        collisions=_estimate([float(e.collisions) for e in eps], config),
        replans=_estimate([float(e.replans) for e in eps], config),
        decision_ms_mean=float(np.mean(means)) if means else None,
        decision_ms_max=max(peaks, default=None),
    )


def summarize_rows(
    rows: dict[str, NavigateFile], learners: list[str], config: ReportConfig
) -> dict[str, UnknownMapRow]:
    """Every row, the learners in ``learners``' order first, then the references."""
    rest = sorted((n for n in rows if n not in learners), key=_reference_rank)
    order = [n for n in learners if n in rows] + rest
    return {name: summarize_row(rows[name], config) for name in order}


def _reference_rank(name: str) -> tuple[int, str]:
    return (REFERENCE_NAMES.index(name) if name in REFERENCE_NAMES else len(REFERENCE_NAMES), name)


def unknown_map_table(unknown: dict[str, UnknownMapRow], conf: str) -> list[str]:
    """The markdown table of :func:`summarize_rows` (no lines without a sensor)."""
    if not unknown:
        return []
    lines = [
        f"| row | seeds | success % [{conf} CI] | steps / oracle [{conf} CI] | collisions "
        f"(mean a seed) [{conf} CI] | replans (mean a seed) | decision ms mean / max | outcomes |",
        "|" + "---|" * 8,
    ]
    for name, r in unknown.items():
        label = f"**{name}**" if r.learned else name
        mean, peak = r.decision_ms_mean, r.decision_ms_max
        ms = "n/a" if mean is None or peak is None else f"{mean:.2f} / {peak:.2f}"
        outcomes = ", ".join(f"{r.outcomes.count(o)} {o}" for o in sorted(set(r.outcomes)))
        lines.append(
            f"| {label} | {len(r.seeds)} "
            f"| {stats.format_estimate(r.success.mean, 0, 100)} "
            f"| {stats.format_estimate(r.steps_over_oracle.mean, 3)} "
            f"| {stats.format_estimate(r.collisions.mean, 2)} "
            f"| {stats.format_estimate(r.replans.mean, 1)} | {ms} | {outcomes} |"
        )
    return lines
