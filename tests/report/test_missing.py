"""Reports of unfinished compare runs (missing learners) and of broken run folders."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest

from uavnav.errors import RunFolderError
from uavnav.records.summary_file import read_summary
from uavnav.report import build_report
from uavnav.report.load_run import load_run
from uavnav.report.summary import summarize_run

from .synthetic_run import write_run

#: Reports whole run folders (figures, animation): `make test-slow` (and .ci/run) runs these.
pytestmark = pytest.mark.slow

LEARNERS = ("dqn", "dqn-er", "proposed")


def _killed_compare(root: Path) -> Path:
    """A compare run that lists four learners: dqn and proposed finished, dqn-er killed after
    12 of 30 episodes, dqn-rs never started."""
    write_run(root, learners=LEARNERS)
    manifest = json.loads((root / "manifest.json").read_text())
    manifest["variants"] = ["dqn", "dqn-er", "dqn-rs", "proposed"]
    (root / "manifest.json").write_text(json.dumps(manifest))
    killed = root / "train" / "dqn-er"
    for name in ("eval.json", "metrics.csv"):
        (killed / name).unlink()
    (root / "flight" / "dqn-er.json").unlink()
    (killed / "config.yaml").write_text("variant: dqn-er\nepisodes: 30\n")
    (killed / "checkpoints").mkdir()
    (killed / "checkpoints" / "progress.json").write_text('{"episodes_done": 12}')
    return root


def test_missing_learners_are_listed_and_left_out(tmp_path: Path) -> None:
    run = load_run(_killed_compare(tmp_path / "run"))
    assert list(run.learners) == ["dqn", "proposed"]
    assert run.missing == {
        "dqn-er": "not trained to the end: 12 of 30 episodes",
        "dqn-rs": "not trained to the end: not started",
    }
    summary = summarize_run(run)
    assert summary.missing == ("dqn-er", "dqn-rs")
    assert summary.missing_reasons == run.missing
    assert set(summary.learners) == {"dqn", "proposed"}
    c2 = summary.claims[1]
    assert c2.verdict != "agrees" and "Missing (not in this check): dqn-er, dqn-rs" in c2.text
    assert summary.claims[2].verdict != "agrees"


def test_report_of_a_killed_compare_shows_the_missing_learners(
    tmp_path: Path, report_config
) -> None:
    root = _killed_compare(tmp_path / "run")
    html = build_report(root, report_config).read_text()
    md = (root / "report.md").read_text()
    for text in (md, html):
        assert "missing: dqn-er (not trained to the end: 12 of 30 episodes)" in text
        assert "missing: dqn-rs (not trained to the end: not started)" in text
        assert "uavnav compare MAP --out DIR --resume" in text
    assert md.index("missing: dqn-er") < md.index("## Results per learner")
    assert json.loads((root / "summary.json").read_text())["missing"] == ["dqn-er", "dqn-rs"]
    assert read_summary(root / "summary.json").missing == ("dqn-er", "dqn-rs")
    assert not (root / "figures" / "views_dqn-er.png").exists()


def test_a_complete_run_has_nothing_missing(reported_run: Path) -> None:
    summary = read_summary(reported_run / "summary.json")
    assert summary.missing == () and summary.missing_reasons == {}
    assert "missing:" not in (reported_run / "report.md").read_text()


def test_a_learner_trained_but_never_flown_is_missing(tmp_path: Path) -> None:
    root = write_run(tmp_path / "run")
    (root / "flight" / "proposed.json").unlink()
    run = load_run(root)
    assert run.missing == {"proposed": "trained but not flown: flight/proposed.json is absent"}
    claims = summarize_run(run).claims
    assert claims[0].verdict == "inconclusive" and "missing" in claims[0].text


def test_a_run_without_any_finished_learner_is_refused(tmp_path: Path) -> None:
    root = _killed_compare(tmp_path / "run")
    for name in ("dqn", "proposed"):
        (root / "train" / name / "eval.json").unlink()
    with pytest.raises(RunFolderError) as info:
        load_run(root)
    message = str(info.value)
    assert "has no learner trained to the end" in message
    for name in ("dqn", "dqn-er", "dqn-rs", "proposed"):
        assert name in message
    assert "--resume" in message


def _cut_mid_row(text: str) -> str:
    return text[: text.rindex("\n", 0, len(text) // 2) + 12]  # a few characters into a row


def _cut_at_a_row(text: str) -> str:
    return "".join(text.splitlines(keepends=True)[:-5])


def _without_seed_1(text: str) -> str:
    """Every row of seed 1 dropped (the seed column read by name, not guessed from the text)."""
    lines = text.splitlines(keepends=True)
    seed = lines[0].rstrip("\r\n").split(",").index("seed")
    return "".join([lines[0], *(ln for ln in lines[1:] if ln.split(",")[seed] != "1")])


@pytest.mark.parametrize(
    ("learner", "edit", "pattern"),
    [
        ("proposed", _cut_mid_row, r"proposed/metrics\.csv line \d+ has \d+ fields"),
        ("proposed", _cut_at_a_row, r"seed 0: 30, seed 1: 25"),
        ("dqn", _without_seed_1, r"eval\.json has seeds \[0, 1\], metrics\.csv \[0\]"),
    ],
    ids=["cut-mid-row", "cut-at-a-row", "a-seed-of-eval-json-missing"],
)
def test_a_cut_metrics_csv_is_named(
    tmp_path: Path, learner: str, edit: Callable[[str], str], pattern: str
) -> None:
    """A metrics.csv cut short, or lacking a seed that eval.json has, is refused, naming why."""
    root = write_run(tmp_path / "run")
    path = root / "train" / learner / "metrics.csv"
    path.write_text(edit(path.read_text()))
    with pytest.raises(RunFolderError, match=pattern):
        load_run(root)


def test_metrics_shorter_than_the_learner_config_are_named(tmp_path: Path) -> None:
    root = write_run(tmp_path / "run", episodes=30)
    (root / "train" / "dqn" / "config.yaml").write_text("episodes: 40\n")
    with pytest.raises(RunFolderError, match=r"dqn/metrics\.csv .*30 episodes per seed.* 40"):
        load_run(root)


@pytest.mark.parametrize(
    ("name", "content", "pattern"),
    [
        ("manifest.json", "{truncated", r"manifest\.json is not valid JSON"),
        ("manifest.json", b"\xff\xd8\xff", r"manifest\.json is not valid JSON"),
        ("manifest.json", '"a string"', r"manifest\.json must hold a JSON object"),
        ("config.yaml", "episodes: [30\n", r"config\.yaml is not valid YAML"),
        ("config.yaml", b"\xff\xfe\x00", r"config\.yaml is not valid YAML"),
        ("config.yaml", "- a list\n", r"config\.yaml must hold a YAML mapping"),
        ("train/dqn/metrics.csv", b"\xff\xfe\x00\x01", r"dqn/metrics\.csv is not a readable CSV"),
        ("train/dqn/config.yaml", "episodes: [", r"dqn/config\.yaml is not valid YAML"),
        (
            "train/dqn/eval.json",
            '{"seeds": [{"seed": 0, "success": true, "steps": 3, "outcome": "goal", '
            '"path": 7, "greedy_actions": "x"}]}',
            r"dqn/eval\.json seeds\[0\]\.path must be a non-empty list",
        ),
        ("flight/dqn.json", '[{"label": 1}]', r"flight/dqn\.json \[0\] lacks key"),
        (
            "references.json",
            '{"astar": {"steps": "x", "length": 1, "waypoints": []}}',
            r"references\.json is truncated or corrupt",
        ),
    ],
)
def test_a_corrupt_file_is_named(
    tmp_path: Path, name: str, content: str | bytes, pattern: str
) -> None:
    root = write_run(tmp_path / "run")
    if isinstance(content, bytes):
        (root / name).write_bytes(content)
    else:
        (root / name).write_text(content)
    with pytest.raises(RunFolderError, match=pattern):
        load_run(root)


def test_cli_report_of_a_corrupt_folder_prints_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uavnav.cli import main

    root = write_run(tmp_path / "run")
    (root / "manifest.json").write_text("{")
    with pytest.raises(SystemExit) as info:
        main(["report", str(root)])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "manifest.json is not valid JSON" in err
    assert len(err.splitlines()) == 1
    assert not (root / "figures").exists()


def test_a_corrupt_generalist_json_is_refused_before_drawing(tmp_path: Path) -> None:
    root = write_run(tmp_path / "run")
    (root / "generalist.json").write_text('{"policies": [{"label": "x"}]}')
    with pytest.raises(RunFolderError, match=r"generalist\.json is not a `uavnav evaluate` record"):
        build_report(root)
    assert not (root / "figures").exists()
