"""``build_report``: a finished compare run folder → figures, animation, viewer and the report.

The report's numbers all come from :func:`~uavnav.report.summary.summarize_run`, which is also
written as ``summary.json``, so a reader (or a test) can recompute every one of them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from uavnav.errors import RunFolderError
from uavnav.io import write_text
from uavnav.records.json_file import read_json
from uavnav.records.summary_file import Estimate, FlightSafety, Summary, write_summary
from uavnav.report.animation import write_animation
from uavnav.report.belief_viewer import write_unknown_viewer
from uavnav.report.config import ReportConfig
from uavnav.report.figures import write_figures
from uavnav.report.learner_estimates import DEFINITIONS
from uavnav.report.load_run import RESUME_HINT, load_run
from uavnav.report.markdown import to_html
from uavnav.report.paper_claims import PLANNING_CLAIM, UNKNOWN_MAP_CLAIM
from uavnav.report.run_data import RunData
from uavnav.report.stats import format_estimate
from uavnav.report.summary import summarize_run
from uavnav.report.unknown_map import UNKNOWN_MAP_DEFINITIONS, unknown_map_table
from uavnav.report.viewer import write_viewer


def _est(entry: Estimate | None, digits: int = 2, scale: float = 1.0, how: str = "iqm") -> str:
    if entry is None:
        return "n/a"
    return format_estimate(entry.iqm if how == "iqm" else entry.mean, digits, scale)


def learner_table(summary: Summary) -> list[str]:
    """The per-learner table (markdown lines): IQM [95 % CI] over seeds."""
    ref = summary.references
    head = (
        "| learner | seeds | episodes to 100 % (W-window) | final success rate % | "
        f"greedy success % | greedy steps (A*: {ref.astar.steps}) | waypoint length, cells | "
        f"flown length, cells (any-angle: {ref.anyangle.length:.2f}) | tracking RMSE, mm |"
    )
    lines = [head, "|" + "---|" * 9]
    for name, e in summary.learners.items():
        full = e.episodes_to_full_success
        reached = f"{full.reached}/{full.of} reached"
        to_full = f"{_est(full, 0)}" if full.iqm.value is not None else "n/a"
        lines.append(
            f"| **{name}** | {len(e.seeds)} | {to_full} ({reached}, W = {min(e.window)}) "
            f"| {_est(e.final_success_rate, 1, 100)} "
            f"| {_est(e.greedy_success, 0, 100, 'mean')} "
            f"| {_est(e.greedy_steps, 1)} | {_est(e.planned_length_cells)} "
            f"| {_est(e.flown_length_cells)} | {_est(e.tracking_rmse_m, 4, 1000)} |"
        )
    return lines


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def card_table(summary: Summary) -> list[str]:
    """What each learner is (markdown lines): its card, built from its resolved config."""
    lines = [
        "| learner | network | observation | replay | L2 λ | tie-break δ | shaping | exploring "
        "starts | other switches | learned parameters | built in |",
        "|" + "---|" * 11,
    ]
    for name, e in summary.learners.items():
        c = e.card
        if c is None:
            lines.append(f"| **{name}** |" + " n/a |" * 10)
            continue
        delta = "none (argmax)" if c.tiebreak_delta is None else f"{c.tiebreak_delta:g}"
        starts = "off" if c.exploring_starts is None else f"{100 * c.exploring_starts:.0f} %"
        cells = [
            c.network,
            c.observation,
            c.replay,
            f"{c.l2:g}",
            delta,
            c.shaping or "none",
            starts,
            "; ".join(c.extras) or "none",
            f"{c.learned_parameters:,}",
            "; ".join(c.built_in) or "nothing",
        ]
        lines.append(f"| **{name}** | " + " | ".join(_cell(x) for x in cells) + " |")
    return lines


def _mm(value: float | None, scale: float = 1000.0, digits: int = 2) -> str:
    return "n/a" if value is None else f"{scale * value:.{digits}f}"


def flight_table(flights: dict[str, tuple[FlightSafety, ...]]) -> list[str]:
    """Is each flight safe to fly? Per learner (``flights``: its entries' ``flight_safety``) and
    flown seed: min clearance to an obstacle cell, tracking RMSE and max error; a flight closer
    than the configured clearance is marked."""
    lines = [
        "| learner | seed | min clearance, m | tracking RMSE, mm | max error, mm | safe? |",
        "|---|---|---|---|---|---|",
    ]
    marked = 0
    for name, safety in flights.items():
        for f in safety:
            if f.collision:
                verdict, marked = "**COLLISION**", marked + 1
            elif f.below_clearance:
                verdict = f"**below clearance** ({f.clearance_m} m)"
                marked += 1
            elif f.below_clearance is None:
                verdict = "n/a (record predates min clearance)"
            else:
                verdict = "yes"
            lines.append(
                f"| {name} | {f.seed} | {_mm(f.min_clearance_m, 1.0, 3)} "
                f"| {_mm(f.rmse_m)} | {_mm(f.max_error_m)} | {verdict} |"
            )
    if len(lines) == 2:
        return ["No learner's greedy path was flown."]
    return [*lines, "", f"{marked} flight(s) marked."]


def learning_table(summary: Summary) -> list[str]:
    """Learned or rule? The learning-free rule's own roll-outs beside each tie-break learner's
    agreement with it, its network alone (δ = 0) and its greedy success at each probed δ."""
    refs = summary.references
    rows = [(refs.rule, "rule only"), (refs.rule_memory, "rule + visit memory")]
    if refs.mdp_planning is not None:
        gamma = refs.mdp_planning.gamma
        label = f"value iteration on the MDP's own rewards (γ {gamma:g})"
        rows.append((refs.mdp_planning, label))
    found = [(r, label) for r, label in rows if r is not None]
    note: list[str] = []
    if refs.rule is None:
        note = ["This run did not record the rule's roll-out (written by an older uavnav)."]
        if not found:
            return [*note, *planning_lines(summary)]
        note.append("")
    lines = [
        *note,
        "| without learning | reaches goal | steps | waypoint length, cells |",
        "|---|---|---|---|",
    ]
    for r, label in found:
        length = f"{r.length:.2f}" if r.length is not None else "–"
        lines.append(
            f"| {label} | {'yes' if r.success else 'no (' + str(r.outcome) + ')'} "
            f"| {r.steps} | {length} |"
        )
    lines += planning_lines(summary)
    if refs.rule is None:
        return lines
    tied = {n: e for n, e in summary.learners.items() if e.has_learning_vs_rule}
    if not tied:
        return [*lines, "", "No learner of this run uses the tie-break."]
    probes = [p.delta for p in next(iter(tied.values())).delta_probe or ()]
    lines += [
        "",
        "| tie-break learner (own δ) | greedy success % | moves as the rule % | same path as "
        "the rule, seeds | network alone (δ = 0): success % | network alone: steps | "
        + " | ".join(f"success % at δ = {d:g}" for d in probes)
        + " |",
        "|" + "---|" * (6 + len(probes)),
    ]
    for name, e in tied.items():
        same = sum(v == 1.0 for v in e.same_path_as_rule.values) if e.same_path_as_rule else 0
        probe = " | ".join(f"{100 * p.greedy_success:.0f}" for p in e.delta_probe or ())
        lines.append(
            f"| **{name}** (δ {e.tiebreak_delta:g}) "
            f"| {_est(e.greedy_success, 0, 100, 'mean')} "
            f"| {_est(e.rule_agreement, 1, 100)} | {same}/{len(e.seeds)} "
            f"| {_est(e.learned_only_success, 0, 100, 'mean')} "
            f"| {_est(e.learned_only_steps, 1)} | {probe} |"
        )
    return lines


def planning_lines(summary: Summary) -> list[str]:
    """The verdict of the check against planning on the MDP's own rewards, under the table."""
    checks = [c for c in summary.claims if c.claim == PLANNING_CLAIM]
    if summary.references.mdp_planning is None:
        return ["", "This run did not record planning on the MDP's own rewards (older uavnav)."]
    return ["", *(f"**{c.text}**" for c in checks)] if checks else []


def improvement_table(summary: Summary) -> list[str]:
    """P(proposed better than X) [95 % CI] on final return and on flown length."""
    if not summary.proposed_vs:
        return ["The run has no `proposed` learner, so no probability of improvement."]
    lines = [
        "| proposed vs | P(higher final return) | P(shorter flown path) |",
        "|---|---|---|",
    ]
    for name, e in summary.proposed_vs.items():
        cells = [format_estimate(e.final_return), format_estimate(e.flown_length_cells)]
        lines.append(f"| {name} | {cells[0]} | {cells[1]} |")
    return lines


def _fmt_ratio(v: Any) -> str:
    return "n/a" if v is None else f"{v:.3f}"


def _who_decides_table(policies: list[dict[str, Any]]) -> list[str]:
    """Tail of the ratio distribution and the share of moves the rule alone would also make."""
    rows = [p for p in policies if p["summary"].get("rule_agreement") is not None]
    if not rows:
        return []
    lines = [
        "| policy | tie-break δ | visit memory | steps / A* p90 | moves as the rule % |",
        "|---|---|---|---|---|",
    ]
    for p in rows:
        s = p["summary"]
        if not p.get("tiebreak"):
            delta = "none (argmax)"
        else:
            delta = "∞" if p.get("tiebreak_delta") is None else f"{p['tiebreak_delta']:g}"
        lines.append(
            f"| {p['label']} | {delta} | {'yes' if p.get('visit_memory') else 'no'} | "
            f"{_fmt_ratio((s.get('ratio') or {}).get('p90'))} | "
            f"{100 * s['rule_agreement']:.0f} |"
        )
    return [*lines, ""]


def held_out_section(root: Path) -> list[str]:
    """Held-out-map results of a generalist checkpoint (``generalist.json``), when present.

    One row per entry of ``policies`` (A*, each policy plain and with the visit memory, the
    rule-only references), so the report shows what ``uavnav evaluate`` printed. A file that is
    not such a record is refused (RunFolderError naming it).
    """
    path = root / "generalist.json"
    if not path.is_file():
        return []
    result = read_json(path, "held-out evaluation of the generalist")
    try:
        return _held_out_lines(root, result)
    except (KeyError, TypeError, IndexError, AttributeError, ValueError) as exc:
        raise RunFolderError(
            f"{path} is not a `uavnav evaluate` record (see docs/run-folder.md): {exc!r}"
        ) from exc


def _held_out_lines(root: Path, result: Any) -> list[str]:
    lines = [
        "## Generalisation to maps never seen in training",
        "",
        f"Greedy policies on {result['policies'][0]['summary']['episodes']} held-out random "
        "maps (seeds disjoint from training). Steps / A* is over the successful episodes.",
        "",
        "| policy | success % | collisions % | timeouts % | steps / A* mean | median | max |",
        "|---|---|---|---|---|---|---|",
    ]
    for policy in result["policies"]:
        s = policy["summary"]
        r = s.get("ratio") or {}
        lines.append(
            f"| {policy['label']} | {100 * s['success_rate']:.0f} | "
            f"{100 * s['collision_rate']:.0f} | {100 * s['timeout_rate']:.0f} | "
            f"{_fmt_ratio(r.get('mean'))} | {_fmt_ratio(r.get('median'))} | "
            f"{_fmt_ratio(r.get('max'))} |"
        )
    lines.append("")
    lines += _who_decides_table(result["policies"])
    labels = [p["label"] for p in result["policies"]]
    if any(label.endswith("visit memory") for label in labels):
        lines += [
            "*+ visit memory*: among the tie-break's valid near-optimal actions the greedy policy "
            "prefers the next cell it has visited least often in this episode, then the one "
            "nearest the goal (without it a memoryless policy can cycle in a dead end). "
            "*rule only*: no learning; the valid neighbour nearest the goal (tie-break with "
            "δ = ∞). *moves as the rule*: the share of moves in which a policy took the action "
            "the rule alone would have taken; near 100 % means the tie-break, not the learned "
            "Q, made the decisions.",
            "",
        ]
    if result.get("delta_overridden"):
        d = result.get("delta")
        lines += [f"Tie-break δ overridden at evaluation: {'∞' if d is None else d}.", ""]
    if (root / "generalist.png").is_file():
        lines += ["![generalist](generalist.png)", ""]
    return lines


def missing_lines(summary: Summary) -> list[str]:
    """One visible line per learner the run lists but did not finish (none when complete)."""
    reasons = summary.missing_reasons
    if not reasons:
        return []
    return [
        *(f"- **missing: {name} ({why})**" for name, why in reasons.items()),
        "",
        f"{RESUME_HINT}; until then the tables, figures and claims below leave "
        f"{'it' if len(reasons) == 1 else 'them'} out.",
        "",
    ]


def planning_reference(summary: Summary) -> str:
    """The header's note on value iteration with the MDP's own rewards (empty when absent)."""
    plan = summary.references.mdp_planning
    if plan is None:
        return ""
    reached = f"{plan.steps} steps" if plan.success else f"never arrives ({plan.outcome})"
    return f", value iteration on the MDP's own rewards (nothing learned) {reached}"


def unknown_map_section(run: RunData, summary: Summary, conf: str) -> list[str]:
    """The map never seen: every learner and reference flown through the run's sensor (no
    lines for a run without one)."""
    rows = summary.unknown_map
    if not rows:
        return []
    first = next(iter(run.unknown_map.values()))
    sensor = first.sensor or {}
    return [
        "## On the map never seen: through the sensor",
        "",
        f"Every learner trained on the belief alone; every row below flies each seed once with "
        f"a {sensor['kind']} of {sensor['range_max_m']} m (range noise {sensor['range_noise']}, "
        f"dropout {sensor['dropout']}, drift {sensor['drift']} m a step), the seed drawing the "
        "noise, so each row meets the same noise on the same seed. Collisions are judged on the "
        "TRUE map. The learners' rows fly each seed's network (bold); D* Lite and replanned A* "
        "take unknown cells as free; the oracle is A* on the true map. Mean over seeds "
        f"[{conf} percentile bootstrap CI].",
        "",
        *unknown_map_table(rows, conf),
        *(f"\n**{c.text}**" for c in summary.claims if c.claim == UNKNOWN_MAP_CLAIM),
        "",
        "What each row's first seed believed, step by step, beside the true map and its path: "
        "[viewer_unknown.html](viewer_unknown.html)",
        "",
    ]


def render_markdown(
    run: RunData, summary: Summary, figures: list[Path], animation: list[Path]
) -> str:
    """The report as markdown; images linked by path relative to the run folder."""
    conf = f"{100 * summary.settings.confidence:.0f} %"
    out = [
        *_opening_lines(summary),
        *_result_sections(run, summary, conf),
        *_claim_lines(summary),
        *_figure_lines(run, figures, animation),
        *held_out_section(run.root),
        *_definition_lines(summary),
        *_run_lines(run),
    ]
    return "\n".join(out)


def _opening_lines(summary: Summary) -> list[str]:
    """The title, the map and its references, and the learners the run is missing."""
    m, refs = summary.map, summary.references
    return [
        f"# uavnav comparison on map '{m['name']}'",
        "",
        f"Map {m['shape'][0]}×{m['shape'][1]}×{m['shape'][2]} cells of "
        f"{m['cell_size'][0]} m, {100 * m['density']:.1f} % obstacles, start {m['start']}, "
        f"goal {m['goal']}. References: A* {refs.astar.steps} steps "
        f"({refs.astar.length:.2f} cells), any-angle "
        f"{refs.anyangle.length:.2f} cells" + planning_reference(summary) + ".",
        "",
        *missing_lines(summary),
    ]


def _result_sections(run: RunData, summary: Summary, conf: str) -> list[str]:
    """The tables: results per learner, the learners' cards, the unknown map, flight safety,
    learned or rule, and the probability that proposed beats each learner."""
    s = summary.settings
    return [
        "## Results per learner",
        "",
        f"Each cell: interquartile mean over seeds [{conf} percentile bootstrap CI, "
        f"{s.resamples} resamples, seed {s.bootstrap_seed}]. W is the success window "
        f"({s.success_window} episodes, or the run's length if shorter). Greedy success is "
        "the mean over seeds (the share of seeds whose greedy roll-out reached the goal).",
        "",
        *learner_table(summary),
        "",
        "## What each learner is",
        "",
        "Each learner's card, built from its resolved `config.yaml`: its network, what it reads, "
        "how it replays experience, and what it is given rather than learns. Learned "
        "parameters count the numbers of its network's parameter pytree, what training changes.",
        "",
        *card_table(summary),
        "",
        *unknown_map_section(run, summary, conf),
        "## Is each flight safe to fly?",
        "",
        "Each greedy path flown as the run's flight config says (its disturbance included): "
        "the flown samples' closest approach to any obstacle cell, and the tracking error.",
        "",
        *flight_table({name: e.flight_safety for name, e in summary.learners.items()}),
        "",
        "## Learned or rule?",
        "",
        "The rule steps to the valid neighbour nearest the goal and learns nothing; a learner's "
        "result is its own only where it does better than the rule, or differs from it. Value "
        "iteration on the MDP's own rewards (+100 goal, −100 obstacle, −1 a step, the learners' "
        "discount) learns nothing either: a planner that learns what cells pay (proposed-plus) "
        "adds something only where it does better than that. The δ columns roll the same "
        "trained networks out again with another tie-break δ.",
        "",
        *learning_table(summary),
        "",
        "## Probability that proposed beats each learner",
        "",
        "P(X > Y) over pairs of seeds, ties counted ½; final return is the mean unshaped return "
        f"over each seed's last W episodes; path length is the flown length in grid units. "
        f"[{conf} bootstrap CI]",
        "",
        *improvement_table(summary),
        "",
    ]


def _claim_lines(summary: Summary) -> list[str]:
    """The paper's claims, each with its verdict, checked against this run."""
    out = ["## The paper's claims, checked against this run", ""]
    for c in summary.claims:
        out.append(f"- **{c.verdict}** — *{c.claim}*: {c.text}")
    return out


def _figure_lines(run: RunData, figures: list[Path], animation: list[Path]) -> list[str]:
    """The figures, the animation and the viewer, linked relative to the run folder."""
    out = ["", "## Figures", ""]
    for path in figures:
        rel = path.relative_to(run.root).as_posix()
        out += [f"![{path.stem}]({rel})", ""]
    for path in animation:
        rel = path.relative_to(run.root).as_posix()
        out += [f"Animation: [{rel}]({rel})" if path.suffix == ".mp4" else f"![flight]({rel})", ""]
    out += ["Interactive 3D viewer: [viewer.html](viewer.html)", ""]
    return out


def _definition_lines(summary: Summary) -> list[str]:
    """What each field of summary.json means."""
    out = ["## Definitions", ""]
    out += [f"- `{k}`: {v}" for k, v in DEFINITIONS.items()]
    if summary.unknown_map:
        out += [f"- `unknown_map.{k}`: {v}" for k, v in UNKNOWN_MAP_DEFINITIONS.items()]
    return out


def _run_lines(run: RunData) -> list[str]:
    """How the run was made: seeds, command, date, versions and the resolved config."""
    man = run.manifest
    return [
        "",
        "## Run",
        "",
        f"- seeds: {man.get('seeds')}",
        f"- command: `{' '.join(str(c) for c in man.get('command', []))}`",
        f"- created: {man.get('created')}",
        "- versions: " + ", ".join(f"{k} {v}" for k, v in man.get("versions", {}).items()),
        "",
        "Resolved config (`config.yaml`):",
        "",
        "```yaml",
        run.config_text.rstrip(),
        "```",
        "",
    ]


def build_report(run_dir: str | Path, config: ReportConfig | None = None) -> Path:
    """Rebuild everything a compare run shows from its files; returns ``report.html``'s path.

    Writes ``figures/*.png``, ``animation.gif`` (+ ``.mp4`` with ffmpeg), ``viewer.html``
    (with a sensor also ``viewer_unknown.html``), ``summary.json``, ``report.md`` and
    ``report.html`` into ``run_dir``.
    """
    cfg = config or ReportConfig()
    run = load_run(run_dir)
    held_out_section(run.root)  # refuse a malformed generalist.json before drawing
    summary = summarize_run(run, cfg)
    write_summary(run.root / "summary.json", summary)
    figures = write_figures(run, summary, run.root / "figures", cfg)
    animation = write_animation(run, run.root / "animation.gif", cfg)
    write_viewer(run, run.root / "viewer.html")
    write_unknown_viewer(run, run.root / "viewer_unknown.html")
    markdown = render_markdown(run, summary, figures, animation)
    write_text(run.root / "report.md", markdown)
    return write_text(
        run.root / "report.html", to_html(markdown, title=f"uavnav report: {run.grid.name}")
    )
