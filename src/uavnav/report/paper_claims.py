"""The paper's claims (Drones 2025) checked against a run, each with a verdict and a sentence.

A claim is ``agrees``, ``disagrees`` or ``inconclusive`` (the run cannot test it: too few
episodes, a learner missing, another map), and its sentence is built from the measured
per-learner estimates (:mod:`uavnav.report.learner_estimates`), so the report never states a
verdict without the numbers behind it. :func:`learned_claim` is uavnav's own check of the claim:
whether proposed's path is learned or the learning-free rule's; :func:`planning_claims` whether
proposed-plus, a planner that learns what cells pay, does better than planning with the MDP's own
rewards and nothing learned; :func:`unknown_map_claims` whether a learned navigator beats D* Lite
on the map never seen.
"""

from __future__ import annotations

import math

from uavnav.records.summary_file import Claim, LearnerSummary, UnknownMapRow
from uavnav.report.run_data import RunData
from uavnav.report.stats import format_estimate
from uavnav.report.style import PAPER_LEARNERS

#: The paper's claims (Drones 2025): proposed reaches 100 % success after this many episodes …
PAPER_PROPOSED_EPISODES = 1500
#: … the other learners are still below 100 % after this many …
PAPER_OTHERS_EPISODES = 2000
#: … and the proposed learner's path is the shortest, about this long (grid units, paper's map).
PAPER_LENGTH_CELLS = 10.72
#: Relative tolerance for "about 10.72".
LENGTH_TOLERANCE = 0.05


def _claim(claim: str, verdict: str, text: str) -> Claim:
    return Claim(claim=claim, verdict=verdict, text=text)


def check_claims(run: RunData, learners: dict[str, LearnerSummary]) -> list[Claim]:
    """The paper's three claims, each with a verdict and a sentence built from measured numbers.

    Verdicts: ``agrees``, ``disagrees``, or ``inconclusive`` where the run cannot test the claim
    (too few episodes, no proposed learner, no baseline, other map).
    """
    prop = learners.get("proposed")
    if prop is None:
        if "proposed" in run.missing:
            text = f"The `proposed` learner is missing ({run.missing['proposed']})."
            return [_claim("all", "inconclusive", text)]
        return [_claim("all", "inconclusive", "The run has no `proposed` learner.")]
    lengths = _paper_lengths(learners)
    return [
        _full_success_claim(prop),
        _baselines_claim(run, learners),
        _shortest_path_claim(run, lengths),
        _path_length_claim(run, lengths),
        learned_claim(run, prop),
    ]


def _full_success_claim(prop: LearnerSummary) -> Claim:
    """Claim 1: proposed reaches 100 % success after 1500 episodes."""
    full = prop.episodes_to_full_success
    n_ep = min(prop.episodes)
    c1 = f"proposed reaches 100 % success within {PAPER_PROPOSED_EPISODES} episodes"
    per_seed = ", ".join("never" if v is None else str(int(v)) for v in full.values)
    w = min(prop.window)
    if full.reached == full.of:
        iqm = full.iqm.value
        verdict = "agrees" if iqm is not None and iqm <= PAPER_PROPOSED_EPISODES else "disagrees"
        text = (
            f"All {full.of} proposed seeds reached a full {w}-episode window of successes, "
            f"after an IQM of {format_estimate(full.iqm, 0)} episodes (per seed: {per_seed}); "
            f"the paper reports {PAPER_PROPOSED_EPISODES}."
        )
    else:
        verdict = "disagrees" if n_ep >= PAPER_PROPOSED_EPISODES else "inconclusive"
        text = (
            f"{full.reached} of {full.of} proposed seeds reached a full {w}-episode window "
            f"of successes within {n_ep} episodes (per seed: {per_seed})"
            + (
                "."
                if n_ep >= PAPER_PROPOSED_EPISODES
                else f", a shorter run than the paper's {PAPER_PROPOSED_EPISODES} episodes."
            )
        )
    return _claim(c1, verdict, text)


def _baselines_claim(run: RunData, learners: dict[str, LearnerSummary]) -> Claim:
    """Claim 2: the baselines stay below 100 % after 2000 episodes."""
    c2 = f"DQN, DQN-ER and DQN-RS stay below 100 % success after {PAPER_OTHERS_EPISODES} episodes"
    baselines = [n for n in PAPER_LEARNERS if n in learners and n != "proposed"]
    if not baselines:
        return _claim(c2, "inconclusive", "The run has none of dqn, dqn-er, dqn-rs.")
    parts, verdicts = [], []
    for name in baselines:
        rate = learners[name].final_success_rate.iqm.value
        assert rate is not None  # every seed has a final success rate
        eps = min(learners[name].episodes)
        parts.append(
            f"{name} ends at {100 * rate:.0f} % (IQM over the last "
            f"{min(learners[name].window)} episodes, after {eps} episodes)"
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
    return _claim(c2, verdict, text)


def _paper_lengths(learners: dict[str, LearnerSummary]) -> dict[str, float]:
    """Each of the paper's learners' planned path length (IQM, grid units), where one has one:
    proposed-plus and the ablations are not its claim."""
    found = {n: e.planned_length_cells.iqm.value for n, e in learners.items()}
    return {n: v for n, v in found.items() if n in PAPER_LEARNERS and v is not None}


def _shortest_path_claim(run: RunData, lengths: dict[str, float]) -> Claim:
    """Claim 3: proposed flies the shortest path of the paper's learners."""
    c3 = "proposed gives the shortest path among the paper's learners"
    if "proposed" not in lengths or len(lengths) < 2:
        return _claim(c3, "inconclusive", "Too few learners reached the goal to compare lengths.")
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
    return _claim(c3, verdict, text)


def _path_length_claim(run: RunData, lengths: dict[str, float]) -> Claim:
    """Claim 3's figure: proposed's path is about 10.72 grid units on the paper's map."""
    c4 = f"proposed's path is about {PAPER_LENGTH_CELLS} grid units (paper's map)"
    length = lengths.get("proposed")
    if length is None:
        return _claim(c4, "inconclusive", "No proposed seed flew a path.")
    rel = (length - PAPER_LENGTH_CELLS) / PAPER_LENGTH_CELLS
    anyangle = run.references["anyangle"].length
    text = (
        f"Measured {length:.2f} grid units, {100 * rel:+.1f} % from {PAPER_LENGTH_CELLS} "
        f"(any-angle reference on this map: {anyangle:.2f})."
    )
    if run.grid.name != "paper":
        return _claim(
            c4,
            "inconclusive",
            text + f" This run's map is {run.grid.name!r}, not "
            "the paper's, so the figure does not apply.",
        )
    close = abs(rel) <= LENGTH_TOLERANCE
    return _claim(c4, "agrees" if close else "disagrees", text)


def learned_claim(run: RunData, prop: LearnerSummary) -> Claim:
    """Not the paper's claim but the test of it: is proposed's greedy path its own, or the path
    the learning-free rule (nearest valid neighbour) takes without any learning?"""
    claim = "proposed's greedy path is learned, not the learning-free rule's (uavnav check)"
    rule = run.rule.get("rule")
    same_path, alone_success = prop.same_path_as_rule, prop.learned_only_success
    if rule is None or same_path is None or alone_success is None or prop.rule_agreement is None:
        return _claim(claim, "inconclusive", "The run did not record the rule's roll-out.")
    n = len(prop.seeds)
    ok = sum(v == 1.0 for v in prop.greedy_success.values)
    same = sum(v == 1.0 for v in same_path.values)
    alone = sum(v == 1.0 for v in alone_success.values)
    agree = prop.rule_agreement.iqm.value
    assert agree is not None  # every seed has a share of moves
    rule_text = (
        f"the rule alone reaches the goal in {rule.steps} steps"
        if rule.success
        else f"the rule alone never arrives ({rule.outcome} after {rule.steps} steps)"
    )
    text = (
        f"{same} of {n} proposed seeds fly cell for cell the rule's path; {rule_text}; "
        f"{100 * agree:.0f} % of proposed's greedy moves (IQM over seeds, δ = "
        f"{prop.tiebreak_delta}) are the rule's; the network alone (δ = 0) reaches the goal in "
        f"{alone} of {n} seeds."
    )
    if ok == 0:
        return _claim(claim, "inconclusive", text + " No proposed seed reached the goal.")
    return _claim(claim, "disagrees" if same == ok else "agrees", text)


#: The planning check's claim, as summary.json and the report's claim list name it.
PLANNING_CLAIM = (
    "proposed-plus's learning does better than planning on the MDP's own rewards (uavnav check)"
)
#: The sentence a planning check ends with when the learner does no better than the reference.
NOTHING_ADDED = "the learning added nothing on this map"


def planning_claims(run: RunData, learners: dict[str, LearnerSummary]) -> list[Claim]:
    """uavnav's check of proposed-plus (none when the run has no such learner): does it do
    better than value iteration on the MDP's own rewards, nothing learned (``mdp_planning``)?
    Better: more of its seeds arrive than the reference does (1 or 0), or, both arriving, fewer
    steps (IQM over the seeds that arrive). Else the verdict says :data:`NOTHING_ADDED`."""
    name = "proposed-plus"
    claim = PLANNING_CLAIM
    if name not in learners:
        if name in run.missing:
            return [_claim(claim, "inconclusive", f"{name} is missing ({run.missing[name]}).")]
        return []
    plan = run.mdp_planning
    if plan is None:
        return [_claim(claim, "inconclusive", "The run did not record mdp_planning.")]
    e = learners[name]
    n = len(e.greedy_success.values)
    ok = sum(v == 1.0 for v in e.greedy_success.values)
    steps = e.greedy_steps.iqm.value
    mine = f"{ok} of {n} {name} seeds reach the goal" + (
        f", in {format_estimate(e.greedy_steps.iqm, 1)} steps (IQM)" if ok else ""
    )
    reference = (
        f"reaches it in {plan.steps} steps"
        if plan.success
        else f"never arrives ({plan.outcome} after {plan.steps} steps)"
    )
    better = ok / n > float(plan.success) or (
        bool(plan.success) and ok > 0 and steps is not None and steps < plan.steps
    )
    text = (
        f"{mine}; value iteration on the MDP's own rewards (γ {plan.gamma:g}, nothing "
        f"learned) {reference}; "
        + ("the learned planner does better." if better else f"{NOTHING_ADDED}.")
    )
    return [_claim(claim, "agrees" if better else "disagrees", text)]


#: What a learned navigator must gain over D* Lite on the map never seen to beat it: points of
#: success, or (at no lower success) this share fewer steps over the oracle's.
BEAT_POINTS = 5.0
BEAT_STEPS = 0.05
#: The check's claim, as summary.json and the report's claim list name it.
UNKNOWN_MAP_CLAIM = "a learned navigator beats D* Lite on the map never seen (uavnav check)"


def _row_rank(row: UnknownMapRow) -> tuple[float, float, float]:
    """Higher is better: success, then fewer steps over the oracle's, then fewer collisions."""
    steps = row.steps_over_oracle.mean.value
    return (
        row.success.mean.value or 0.0,
        -(steps if steps is not None else math.inf),
        -(row.collisions.mean.value or 0.0),
    )


def _row_words(name: str, row: UnknownMapRow) -> str:
    return (
        f"{name} arrives on {format_estimate(row.success.mean, 0, 100)} % of seeds, "
        f"in {format_estimate(row.steps_over_oracle.mean, 2)} × the oracle's steps, with "
        f"{format_estimate(row.collisions.mean, 2)} collisions a seed"
    )


def unknown_map_claims(rows: dict[str, UnknownMapRow]) -> list[Claim]:
    """uavnav's check on the map never seen (none without a sensor or a learned row): does the
    best learned row beat D* Lite (unknown cells free) by :data:`BEAT_POINTS` points of
    success, or by :data:`BEAT_STEPS` fewer steps over the oracle's at no lower success? Means
    over the run's seeds; D* Lite winning is said as plainly as a learner winning."""
    learned = {n: r for n, r in rows.items() if r.learned}
    if not learned:
        return []
    claim = UNKNOWN_MAP_CLAIM
    dstar = rows.get("dstar-lite")
    if dstar is None or dstar.success.mean.value is None:
        return [_claim(claim, "inconclusive", "The run has no D* Lite row to compare with.")]
    name, best = max(learned.items(), key=lambda item: _row_rank(item[1]))
    points = 100 * ((best.success.mean.value or 0.0) - dstar.success.mean.value)
    mine, theirs = best.steps_over_oracle.mean.value, dstar.steps_over_oracle.mean.value
    fewer = mine is not None and theirs is not None and mine <= (1 - BEAT_STEPS) * theirs
    beats = points >= BEAT_POINTS or (points >= 0 and fewer)
    margin = f"{points:+.0f} points of success"
    if mine is not None and theirs is not None:
        margin += f", {100 * (mine / theirs - 1):+.0f} % steps over the oracle's"
    verdict = (
        "the learned navigator beats D* Lite"
        if beats
        else f"D* Lite is not beaten (asked: ≥ {BEAT_POINTS:g} points of success, or "
        f"≥ {100 * BEAT_STEPS:g} % fewer steps at no lower success)"
    )
    text = (
        f"The best learned row: {_row_words(name, best)}; {_row_words('D* Lite', dstar)}: "
        f"{margin}, so {verdict}."
    )
    return [_claim(claim, "agrees" if beats else "disagrees", text)]
