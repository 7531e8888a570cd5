"""The report of a synthetic run: files, pictures, and numbers recomputed here from the CSV/JSON."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy import stats as sps
from typer.testing import CliRunner

from uavnav.cli import app
from uavnav.errors import RunFolderError
from uavnav.records.summary_file import Interval, read_summary
from uavnav.report import build_report, summarize
from uavnav.report.load_run import load_run
from uavnav.report.style import pixel_size

from .synthetic_run import write_run

LEARNERS = ("dqn", "proposed")


def _read_csv(path: Path) -> dict[int, list[dict[str, str]]]:
    out: dict[int, list[dict[str, str]]] = {}
    with path.open() as fh:
        for row in csv.DictReader(fh):
            out.setdefault(int(row["seed"]), []).append(row)
    return out


def _first_full_window(success: list[int], w: int) -> float:
    """Brute force: the first episode e such that episodes e-w+1 … e all succeeded."""
    for e in range(w, len(success) + 1):
        if all(success[e - w : e]):
            return float(e)
    return math.nan


def test_every_output_file_is_written(reported_run: Path):
    for name in ("report.md", "report.html", "summary.json", "viewer.html", "animation.gif"):
        assert (reported_run / name).is_file(), name
    html = (reported_run / "report.html").read_text()
    assert "<table>" in html and 'src="figures/top_view.png"' in html


@pytest.mark.parametrize(
    ("stem", "kind"),
    [("curves_all", "curves"), ("top_view", "top_view"), ("lengths", "lengths")]
    + [(f"views_{n}", "views") for n in LEARNERS]
    + [(f"curves_{n}", "curves") for n in LEARNERS],
)
def test_figures_have_the_stated_size_and_are_not_blank(reported_run: Path, stem: str, kind: str):
    path = reported_run / "figures" / f"{stem}.png"
    with Image.open(path) as im:
        assert im.format == "PNG"
        assert im.size == pixel_size(kind)
        pixels = np.asarray(im.convert("L"), dtype=float)
    assert pixels.std() > 10  # a blank or single-colour canvas has ~0
    assert (pixels < 128).mean() > 0.005  # some dark ink: text, lines


def test_animation_has_the_configured_frames(reported_run: Path, report_config):
    with Image.open(reported_run / "animation.gif") as im:
        assert im.n_frames == report_config.animation_frames > 1
        first = np.asarray(im.convert("L"), dtype=float)
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("L"), dtype=float)
    assert not np.array_equal(first, last)  # the quadrotors moved
    assert (reported_run / "animation.gif").stat().st_size < 5 * 2**20


def test_viewer_is_self_contained_and_names_every_learner_trace(reported_run: Path):
    html = (reported_run / "viewer.html").read_text()
    assert "cdn.plot.ly" not in html.split("<body>")[0]  # no script fetched from the network
    assert "Plotly.newPlot" in html
    for learner in LEARNERS:
        for seed in (0, 1):
            assert f"{learner} grid path (seed {seed})" in html
    assert "proposed flown (seed 0)" in html and "dqn flown (seed 0)" in html
    assert "dqn flown (seed 1)" not in html  # dqn seed 1 failed: nothing flown


@pytest.mark.parametrize("source", ["summary.json", "summarize()"])
def test_summary_numbers_recomputed_from_the_run_files(
    reported_run: Path, report_config, source: str
):
    """Both the file the report wrote and a fresh ``summarize`` hold the numbers recomputed
    here, independently, from metrics.csv, eval.json and flight/*.json."""
    if source == "summary.json":
        summary = read_summary(reported_run / "summary.json")
    else:
        summary = summarize(reported_run, report_config)
    w = report_config.success_window
    for learner in LEARNERS:
        rows = _read_csv(reported_run / "train" / learner / "metrics.csv")
        entry = summary.learners[learner]
        final_rate, final_ret, to_full = [], [], []
        for seed in sorted(rows):
            ep = sorted(rows[seed], key=lambda r: int(r["episode"]))
            success = [int(r["success"]) for r in ep]
            final_rate.append(sum(success[-w:]) / w)
            final_ret.append(sum(float(r["reward"]) for r in ep[-w:]) / w)
            to_full.append(_first_full_window(success, w))
        assert entry.final_success_rate.values == pytest.approx(final_rate)
        assert entry.final_success_rate.iqm.value == pytest.approx(sps.trim_mean(final_rate, 0.25))
        assert entry.final_return.values == pytest.approx(final_ret)
        assert entry.final_return.mean.value == pytest.approx(np.mean(final_ret))
        got = [math.nan if v is None else v for v in entry.episodes_to_full_success.values]
        assert got == pytest.approx(to_full, nan_ok=True)

        ev = json.loads((reported_run / "train" / learner / "eval.json").read_text())
        ok = [float(s["success"]) for s in ev["seeds"]]
        assert entry.greedy_success.mean.value == pytest.approx(np.mean(ok))
        steps = [s["steps"] for s in ev["seeds"] if s["success"]]
        assert entry.greedy_steps.iqm.value == pytest.approx(sps.trim_mean(steps, 0.25))

        flights = json.loads((reported_run / "flight" / f"{learner}.json").read_text())
        flown = [
            float(np.linalg.norm(np.diff(np.array(f["flown"]), axis=0), axis=1).sum())
            for f in flights
        ]  # cell_size 1 m: metres = grid units
        assert entry.flown_length_cells.values == pytest.approx(flown)
        assert entry.tracking_rmse_m.values == pytest.approx([f["rmse_m"] for f in flights])
        assert entry.planned_length_cells.iqm.value == pytest.approx(
            sps.trim_mean([f["planned_length_cells"] for f in flights], 0.25)
        )
    # proposed vs dqn on final return: brute-force pair count, ties ½
    x = summary.learners["proposed"].final_return.values
    y = summary.learners["dqn"].final_return.values
    assert None not in x and None not in y
    pairs = [1.0 if a > b else 0.5 if a == b else 0.0 for a in x for b in y]
    p = summary.proposed_vs["dqn"].final_return
    assert p.value == pytest.approx(np.mean(pairs))
    assert p.low is not None and p.value is not None and p.high is not None
    assert p.low <= p.value <= p.high


def test_report_prints_the_computed_numbers_and_claims(reported_run: Path):
    summary = read_summary(reported_run / "summary.json")
    md = (reported_run / "report.md").read_text()
    rate = summary.learners["proposed"].final_success_rate.iqm
    assert rate.value is not None and rate.low is not None and rate.high is not None
    assert f"{100 * rate.value:.1f} [{100 * rate.low:.1f}, {100 * rate.high:.1f}]" in md
    for claim in summary.claims:
        assert claim.text in md
    verdicts = {c.claim.split(" ")[0]: c.verdict for c in summary.claims}
    assert set(verdicts.values()) <= {"agrees", "disagrees", "inconclusive"}
    # tiny map: the paper's 10.72 cannot apply; both proposed seeds reach a full 10-window
    assert summary.claims[3].verdict == "inconclusive"
    assert summary.claims[0].verdict == "agrees"
    assert "'seeds': [0, 1]" not in md and "seeds: [0, 1]" in md
    assert "numpy 2.4.6" in md


def test_missing_file_is_named(tmp_path: Path):
    root = write_run(tmp_path / "run")
    (root / "references.json").unlink()
    with pytest.raises(RunFolderError, match=r"references\.json is missing"):
        load_run(root)
    result = CliRunner().invoke(app, ["report", str(root)])
    assert isinstance(result.exception, RunFolderError)
    assert "references.json" in str(result.exception)


def test_malformed_files_are_refused_before_drawing(tmp_path: Path):
    root = write_run(tmp_path / "run")
    shutil.move(root / "train" / "dqn" / "metrics.csv", root / "metrics.bak")
    with pytest.raises(RunFolderError, match=r"dqn/metrics\.csv is missing"):
        build_report(root)
    assert not (root / "figures").exists()
    shutil.move(root / "metrics.bak", root / "train" / "dqn" / "metrics.csv")
    ev_path = root / "train" / "proposed" / "eval.json"
    ev = json.loads(ev_path.read_text())
    ev["seeds"][0]["greedy_actions"] = [[[0]]]
    ev_path.write_text(json.dumps(ev))
    with pytest.raises(RunFolderError, match=r"greedy_actions has shape \(1, 1, 1\)"):
        load_run(root)


def test_a_learner_that_never_flew_is_reported_as_such(tmp_path: Path):
    from uavnav.report.learner_views import plot_learner_views
    from uavnav.report.path_figures import plot_lengths
    from uavnav.report.summary import summarize_run

    root = write_run(tmp_path / "run", fail=(("dqn", 0), ("dqn", 1)))
    run = load_run(root)
    summary = summarize_run(run)
    dqn = summary.learners["dqn"]
    assert dqn.greedy_success.mean.value == 0.0
    assert dqn.flown_length_cells.iqm == Interval(value=None, low=None, high=None, n=0)
    assert summary.proposed_vs["dqn"].flown_length_cells.value is None
    c3 = summary.claims[2]
    assert c3.verdict == "inconclusive" and "Too few learners" in c3.text
    for path in (
        plot_learner_views(run, "dqn", tmp_path / "views.png"),
        plot_lengths(run, summary, tmp_path / "lengths.png"),
    ):
        with Image.open(path) as im:
            assert np.asarray(im.convert("L"), dtype=float).std() > 10
