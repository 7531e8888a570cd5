"""The report's numbers, as data: per-learner estimates over seeds and the paper's claims checked.

:func:`summarize` returns (and ``build_report`` writes as ``summary.json``) every number the
report prints, with the per-seed values behind each estimate, so that each can be recomputed from
``metrics.csv``, ``eval.json`` and ``flight/<variant>.json`` alone. Definitions are in
:data:`DEFINITIONS`; every interval is :func:`~uavnav.report.stats.interval_estimate` with the
config's resamples, confidence and a fresh Generator seeded with ``bootstrap_seed``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from uavnav.report import stats
from uavnav.report.config import ReportConfig
from uavnav.report.run_folder import load_run
from uavnav.report.run_records import Flight, LearnerRun, RunData
from uavnav.report.style import PAPER_LEARNERS

#: The paper's claims (Drones 2025): proposed reaches 100 % success after this many episodes …
PAPER_PROPOSED_EPISODES = 1500
#: … the other learners are still below 100 % after this many …
PAPER_OTHERS_EPISODES = 2000
#: … and the proposed learner's path is the shortest, about this long (grid units, paper's map).
PAPER_LENGTH_CELLS = 10.72
#: Relative tolerance for "about 10.72".
LENGTH_TOLERANCE = 0.05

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


def flown_length_cells(flight: Flight, cell_size: tuple[float, float, float]) -> float:
    """Length of the flown polyline in grid units (per-axis division by the cell size)."""
    pts = flight.flown / np.asarray(cell_size)
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def _metric(seeds: list[int], values: list[float], config: ReportConfig) -> dict[str, Any]:
    kw = dict(resamples=config.resamples, confidence=config.confidence, seed=config.bootstrap_seed)
    arr = np.array(values, dtype=float)
    return {
        "seeds": seeds,
        "values": [None if math.isnan(v) else float(v) for v in arr],
        "iqm": stats.interval_estimate(arr, "iqm", **kw).as_dict(),
        "mean": stats.interval_estimate(arr, "mean", **kw).as_dict(),
    }


def summarize_learner(run: RunData, learner: LearnerRun, config: ReportConfig) -> dict[str, Any]:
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
    full = _metric(seeds, to_full, config)
    reached_count = sum(not math.isnan(v) for v in to_full)
    if reached_count < len(seeds):  # a censored seed: no honest IQM over all seeds
        for key in ("iqm", "mean"):
            full[key] = {"value": None, "low": None, "high": None, "n": 0}
    full.update(reached=reached_count, of=len(seeds))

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
    episodes = [learner.metrics[s].n_episodes for s in seeds]
    out = {
        "seeds": seeds,
        "episodes": episodes,
        "window": windows,
        "episodes_to_full_success": full,
        "final_success_rate": _metric(seeds, final_rate, config),
        "final_return": _metric(seeds, final_ret, config),
        "greedy_success": _metric(eval_seeds, [float(v) for v in ok], config),
        "greedy_steps": steps,
        "astar_steps": astar.steps,
        "planned_length_cells": _metric(
            flight_seeds, [f.planned_length_cells for f in flights], config
        ),
        "flown_length_cells": flown,
        "anyangle_length": anyangle.length,
        "tracking_rmse_m": _metric(flight_seeds, [f.rmse_m for f in flights], config),
        "flight_safety": flight_safety(flights),
    }
    if learner.learning_vs_rule is not None:
        out.update(learning_vs_rule(run, learner, config))
    return out


def flight_safety(flights: list[Flight]) -> list[dict[str, Any]]:
    """Per flown seed: RMSE, max error, min clearance, the configured clearance and the marks
    (None where a flight record predates the field)."""
    out = []
    for f in flights:
        rec = f.record
        out.append(
            {
                "seed": f.seed,
                "rmse_m": f.rmse_m,
                "max_error_m": rec.get("max_error_m"),
                "min_clearance_m": rec.get("min_clearance_m"),
                "clearance_m": rec.get("clearance_m"),
                "below_clearance": rec.get("below_clearance"),
                "collision": rec.get("collision"),
            }
        )
    return out


def learning_vs_rule(run: RunData, learner: LearnerRun, config: ReportConfig) -> dict[str, Any]:
    """How much of a tie-break learner's result is learned: its agreement with the rule, the
    network alone (δ = 0), whether its path is the rule's, and its greedy success at each probed
    δ (same networks)."""
    rec = learner.learning_vs_rule or {}
    seeds = sorted(learner.evals)
    alone = {int(r["seed"]): r for r in rec["learned_only"]}
    rule_cells = run.rule.get("rule", {}).get("cells")
    same = [
        float(rule_cells is not None and np.array_equal(learner.evals[s].path, rule_cells))
        for s in seeds
    ]
    return {
        "tiebreak_delta": rec.get("tiebreak_delta"),
        "rule_agreement": _metric(seeds, [float(v) for v in rec["rule_agreement"]], config),
        "learned_only_success": _metric(seeds, [float(alone[s]["success"]) for s in seeds], config),
        "learned_only_steps": _metric(
            seeds,
            [float(alone[s]["steps"]) if alone[s]["success"] else math.nan for s in seeds],
            config,
        ),
        "same_path_as_rule": _metric(seeds, same, config),
        "delta_probe": [
            {
                "delta": p["delta"],
                "greedy_success": sum(bool(r["success"]) for r in p["seeds"]) / len(p["seeds"]),
                "greedy_steps": [r["steps"] if r["success"] else None for r in p["seeds"]],
            }
            for p in rec["delta_probe"]
        ],
    }


def _values(entry: dict[str, Any]) -> np.ndarray:
    return np.array([math.nan if v is None else v for v in entry["values"]], dtype=float)


def compare_proposed(learners: dict[str, dict[str, Any]], config: ReportConfig) -> dict[str, Any]:
    """P(proposed better than each other learner) on final return and on flown path length."""
    if "proposed" not in learners:
        return {}
    kw = dict(resamples=config.resamples, confidence=config.confidence, seed=config.bootstrap_seed)
    out: dict[str, Any] = {}
    for name, entry in learners.items():
        if name == "proposed":
            continue
        out[name] = {}
        for metric, higher in _HIGHER_IS_BETTER.items():
            x, y = _values(learners["proposed"][metric]), _values(entry[metric])
            sign = 1.0 if higher else -1.0
            out[name][metric] = stats.improvement_estimate(sign * x, sign * y, **kw).as_dict()
    return out


def _fmt(value: float | None, digits: int = 2) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def _fmt_est(est: dict[str, Any], digits: int = 2) -> str:
    if est["value"] is None:
        return "n/a"
    return f"{est['value']:.{digits}f} [{est['low']:.{digits}f}, {est['high']:.{digits}f}]"


def _claim(claim: str, verdict: str, text: str) -> dict[str, str]:
    return {"claim": claim, "verdict": verdict, "text": text}


def check_claims(run: RunData, learners: dict[str, dict[str, Any]]) -> list[dict[str, str]]:
    """The paper's three claims, each with a verdict and a sentence built from measured numbers.

    Verdicts: ``agrees``, ``disagrees``, or ``inconclusive`` where the run cannot test the claim
    (too few episodes, no proposed learner, no baseline, other map).
    """
    claims = []
    baselines = [n for n in PAPER_LEARNERS if n in learners and n != "proposed"]
    prop = learners.get("proposed")
    if prop is None:
        if "proposed" in run.missing:
            text = f"The `proposed` learner is missing ({run.missing['proposed']})."
            return [_claim("all", "inconclusive", text)]
        return [_claim("all", "inconclusive", "The run has no `proposed` learner.")]

    # 1. proposed reaches 100 % success after 1500 episodes.
    full = prop["episodes_to_full_success"]
    n_ep = min(prop["episodes"])
    c1 = f"proposed reaches 100 % success within {PAPER_PROPOSED_EPISODES} episodes"
    per_seed = ", ".join("never" if v is None else str(int(v)) for v in full["values"])
    w = min(prop["window"])
    if full["reached"] == full["of"]:
        iqm = full["iqm"]["value"]
        verdict = "agrees" if iqm <= PAPER_PROPOSED_EPISODES else "disagrees"
        text = (
            f"All {full['of']} proposed seeds reached a full {w}-episode window of successes, "
            f"after an IQM of {_fmt_est(full['iqm'], 0)} episodes (per seed: {per_seed}); the "
            f"paper reports {PAPER_PROPOSED_EPISODES}."
        )
    else:
        verdict = "disagrees" if n_ep >= PAPER_PROPOSED_EPISODES else "inconclusive"
        text = (
            f"{full['reached']} of {full['of']} proposed seeds reached a full {w}-episode window "
            f"of successes within {n_ep} episodes (per seed: {per_seed})"
            + (
                "."
                if n_ep >= PAPER_PROPOSED_EPISODES
                else f", a shorter run than the paper's {PAPER_PROPOSED_EPISODES} episodes."
            )
        )
    claims.append(_claim(c1, verdict, text))

    # 2. the baselines stay below 100 % after 2000 episodes.
    c2 = f"DQN, DQN-ER and DQN-RS stay below 100 % success after {PAPER_OTHERS_EPISODES} episodes"
    if not baselines:
        claims.append(_claim(c2, "inconclusive", "The run has none of dqn, dqn-er, dqn-rs."))
    else:
        parts, verdicts = [], []
        for name in baselines:
            rate = learners[name]["final_success_rate"]["iqm"]["value"]
            eps = min(learners[name]["episodes"])
            parts.append(
                f"{name} ends at {100 * rate:.0f} % (IQM over the last "
                f"{min(learners[name]['window'])} episodes, after {eps} episodes)"
            )
            if rate >= 1.0:
                verdicts.append("disagrees")
            elif eps >= PAPER_OTHERS_EPISODES:
                verdicts.append("agrees")
            else:
                verdicts.append("inconclusive")
        verdict = (
            "disagrees"
            if "disagrees" in verdicts
            else ("agrees" if all(v == "agrees" for v in verdicts) else "inconclusive")
        )
        text = "; ".join(parts) + "."
        if verdict == "inconclusive":
            text += f" The run is shorter than the paper's {PAPER_OTHERS_EPISODES} episodes."
        absent = [n for n in PAPER_LEARNERS if n in run.missing and n != "proposed"]
        if absent:
            text += f" Missing (not in this check): {', '.join(absent)}."
            verdict = "inconclusive" if verdict == "agrees" else verdict
        claims.append(_claim(c2, verdict, text))

    # 3. proposed flies the shortest path, about 10.72 grid units.
    c3 = "proposed gives the shortest path among the paper's learners"
    lengths = {  # the paper's four only: proposed-plus and the ablations are not its claim
        n: e["planned_length_cells"]["iqm"]["value"]
        for n, e in learners.items()
        if n in PAPER_LEARNERS and e["planned_length_cells"]["iqm"]["value"] is not None
    }
    if "proposed" not in lengths or len(lengths) < 2:
        claims.append(
            _claim(c3, "inconclusive", "Too few learners reached the goal to compare lengths.")
        )
    else:
        others = {n: v for n, v in lengths.items() if n != "proposed"}
        best_other = min(others, key=others.get)  # type: ignore[arg-type]
        mine, theirs = lengths["proposed"], others[best_other]
        relation = (
            "shorter than" if mine < theirs else ("tied with" if mine == theirs else "longer than")
        )
        text = (
            f"Proposed's waypoint path is {mine:.2f} grid units (IQM), {relation} the "
            f"shortest other learner, {best_other}, at {theirs:.2f}."
        )
        verdict = "agrees" if mine < theirs else "disagrees"
        absent = [n for n in run.missing if n in PAPER_LEARNERS]
        if absent and verdict == "agrees":  # a missing learner might fly shorter
            text += f" Missing (not compared): {', '.join(absent)}."
            verdict = "inconclusive"
        claims.append(_claim(c3, verdict, text))
    c4 = f"proposed's path is about {PAPER_LENGTH_CELLS} grid units (paper's map)"
    length = lengths.get("proposed")
    if length is None:
        claims.append(_claim(c4, "inconclusive", "No proposed seed flew a path."))
    else:
        rel = (length - PAPER_LENGTH_CELLS) / PAPER_LENGTH_CELLS
        anyangle = run.references["anyangle"].length
        text = (
            f"Measured {length:.2f} grid units, {100 * rel:+.1f} % from {PAPER_LENGTH_CELLS} "
            f"(any-angle reference on this map: {anyangle:.2f})."
        )
        if run.grid.name != "paper":
            claims.append(
                _claim(
                    c4,
                    "inconclusive",
                    text + f" This run's map is {run.grid.name!r}, not "
                    "the paper's, so the figure does not apply.",
                )
            )
        else:
            close = abs(rel) <= LENGTH_TOLERANCE
            claims.append(_claim(c4, "agrees" if close else "disagrees", text))
    claims.append(learned_claim(run, prop))
    return claims


def learned_claim(run: RunData, prop: dict[str, Any]) -> dict[str, str]:
    """Not the paper's claim but the test of it: is proposed's greedy path its own, or the path
    the learning-free rule (nearest valid neighbour) takes without any learning?"""
    claim = "proposed's greedy path is learned, not the learning-free rule's (uavnav check)"
    rule = run.rule.get("rule")
    if rule is None or "same_path_as_rule" not in prop:
        return _claim(claim, "inconclusive", "The run did not record the rule's roll-out.")
    n = len(prop["seeds"])
    ok = sum(v == 1.0 for v in prop["greedy_success"]["values"])
    same = sum(v == 1.0 for v in prop["same_path_as_rule"]["values"])
    alone = sum(v == 1.0 for v in prop["learned_only_success"]["values"])
    agree = prop["rule_agreement"]["iqm"]["value"]
    rule_text = (
        f"the rule alone reaches the goal in {rule['steps']} steps"
        if rule["success"]
        else f"the rule alone never arrives ({rule['outcome']} after {rule['steps']} steps)"
    )
    text = (
        f"{same} of {n} proposed seeds fly cell for cell the rule's path; {rule_text}; "
        f"{100 * agree:.0f} % of proposed's greedy moves (IQM over seeds, δ = "
        f"{prop['tiebreak_delta']}) are the rule's; the network alone (δ = 0) reaches the goal in "
        f"{alone} of {n} seeds."
    )
    if ok == 0:
        return _claim(claim, "inconclusive", text + " No proposed seed reached the goal.")
    return _claim(claim, "disagrees" if same == ok else "agrees", text)


def summarize_run(run: RunData, config: ReportConfig | None = None) -> dict[str, Any]:
    """The report's table, comparisons and claim checks for a loaded run (JSON-ready)."""
    config = config or ReportConfig()
    learners = {name: summarize_learner(run, lr, config) for name, lr in run.learners.items()}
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
                k: {f: r.get(f) for f in ("success", "steps", "outcome", "length")}
                for k, r in run.rule.items()
            },
        },
        "learners": learners,
        "missing": list(run.missing),
        "missing_reasons": dict(run.missing),
        "proposed_vs": compare_proposed(learners, config),
        "claims": check_claims(run, learners),
    }


def summarize(run_dir: str | Path, config: ReportConfig | None = None) -> dict[str, Any]:
    """Load the run folder ``run_dir`` and compute every number of its report."""
    return summarize_run(load_run(run_dir), config)
