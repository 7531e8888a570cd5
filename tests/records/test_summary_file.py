"""summary.json's record: read, written back byte for byte, a malformed file refused by name, and
``summarize_run`` writing the bytes it wrote before the record existed.

Every fixture was written before the record existed: ``summary.json`` by ``uavnav report`` of a
tiny compare run, ``summary_tiebreak.json`` of the paper map's five learners (the tie-break's
numbers, learned or rule), ``summary_sensor.json`` of a run with a sensor (the rows on the map
never seen), and ``summary_synthetic.json`` by ``summarize_run`` of the report tests' synthetic
folder (``write_run``, learners dqn, proposed and proposed-plus, 200 resamples)."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import pytest

from uavnav.errors import RunFolderError
from uavnav.records.summary_file import (
    Claim,
    FullSuccess,
    Interval,
    LearnerCard,
    LearnerSummary,
    Summary,
    UnknownMapRow,
    read_summary,
    write_summary,
)

FIXTURES = Path(__file__).parent / "fixtures"
FILES = ["summary.json", "summary_tiebreak.json", "summary_sensor.json", "summary_synthetic.json"]


@pytest.mark.parametrize("name", FILES)
def test_a_file_reads_into_its_record_and_writes_back_the_same_bytes(
    name: str, tmp_path: Path
) -> None:
    record = read_summary(FIXTURES / name)
    assert isinstance(record, Summary)
    out = write_summary(tmp_path / "summary.json", record)
    assert out.read_bytes() == (FIXTURES / name).read_bytes()
    assert read_summary(out) == record


def test_the_record_holds_the_file_s_quantities() -> None:
    record = read_summary(FIXTURES / "summary.json")
    assert record.map["name"] == "tiny" and record.settings.resamples == 400
    assert list(record.learners) == ["dqn", "proposed"] and record.missing == ()
    dqn = record.learners["dqn"]
    assert isinstance(dqn, LearnerSummary) and isinstance(dqn.episodes_to_full_success, FullSuccess)
    assert dqn.seeds == (0, 1) and dqn.episodes == (30, 30) and dqn.window == (10, 10)
    assert dqn.episodes_to_full_success.values == (27.0, 24.0)
    assert isinstance(dqn.card, LearnerCard) and dqn.card.learned_parameters == 4806
    assert dqn.rule_agreement is None and not dqn.has_learning_vs_rule
    assert record.references.astar.steps == 9 and record.references.rule is None
    plan = record.references.mdp_planning
    assert plan is not None and (plan.gamma, plan.sweeps, plan.converged) == (0.99, 12, True)
    assert record.proposed_vs["dqn"].final_return == Interval(0.5, 0.0, 1.0, 2)
    assert all(isinstance(c, Claim) for c in record.claims)
    assert record.claims[0].verdict == "agrees"


def test_a_tie_break_learner_holds_the_learned_or_rule_numbers() -> None:
    record = read_summary(FIXTURES / "summary_tiebreak.json")
    proposed = record.learners["proposed"]
    assert proposed.has_learning_vs_rule and proposed.tiebreak_delta == 1.0
    assert proposed.same_path_as_rule is not None and len(proposed.same_path_as_rule.values) == 3
    assert [p.delta for p in proposed.delta_probe or ()] == [0.0, 0.5, 1.0, 5.0, 20.0]
    assert record.references.rule is not None and record.references.rule_memory is not None
    assert not record.learners["dqn"].has_learning_vs_rule


def test_the_rows_on_the_map_never_seen_are_records() -> None:
    record = read_summary(FIXTURES / "summary_sensor.json")
    assert record.unknown_map, "the fixture is of a run with a sensor"
    for name, row in record.unknown_map.items():
        assert isinstance(row, UnknownMapRow)
        assert len(row.seeds) == len(row.outcomes) == len(row.success.values), name
        assert row.learned == (name in record.learners)


def _written(tmp_path: Path, change) -> Path:
    data = json.loads((FIXTURES / "summary_tiebreak.json").read_text())
    change(data)
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.pop("claims"), r"lacks key\(s\) \['claims'\]"),
        (lambda d: d.update(learners=[1]), "learners must be a JSON object"),
        (
            lambda d: d["learners"]["dqn"].pop("greedy_steps"),
            r"learners\.dqn lacks key\(s\) \['greedy_steps'\]",
        ),
        (
            lambda d: d["learners"]["proposed"].pop("delta_probe"),
            r"learners\.proposed lacks key\(s\) \['delta_probe'\]",
        ),
        (lambda d: d["settings"].pop("confidence"), r"settings lacks key\(s\) \['confidence'\]"),
        (lambda d: d["references"].pop("astar"), r"references lacks key\(s\) \['astar'\]"),
        (lambda d: d["claims"][2].pop("verdict"), r"claims\[2\] lacks key\(s\) \['verdict'\]"),
        (lambda d: d["learners"]["dqn"]["final_return"].pop("iqm"), "truncated or corrupt"),
        (lambda d: d["learners"]["dqn"]["card"].pop("network"), "truncated or corrupt"),
    ],
)
def test_a_malformed_file_is_refused_naming_it(tmp_path: Path, change, message: str) -> None:
    path = _written(tmp_path, change)
    with pytest.raises(RunFolderError, match=message) as refused:
        read_summary(path)
    assert str(path) in str(refused.value)


def test_a_missing_or_corrupt_file_is_refused_naming_it(tmp_path: Path) -> None:
    with pytest.raises(RunFolderError, match=r"summary\.json is missing"):
        read_summary(tmp_path / "summary.json")
    shutil.copy(FIXTURES / "summary.json", tmp_path / "summary.json")
    with (tmp_path / "summary.json").open("a") as fh:
        fh.write("{")
    with pytest.raises(RunFolderError, match="is not valid JSON"):
        read_summary(tmp_path / "summary.json")


def test_summarize_run_writes_the_bytes_it_wrote_before_the_record(tmp_path: Path) -> None:
    """The report tests' synthetic folder, summarized as ``summary_synthetic.json`` was before
    summary.json had a record (only the folder's path differs)."""
    from report.synthetic_run import write_run
    from uavnav.report.config import ReportConfig
    from uavnav.report.load_run import load_run
    from uavnav.report.summary import summarize_run

    expected = FIXTURES / "summary_synthetic.json"
    root = write_run(tmp_path / "compare", learners=("dqn", "proposed", "proposed-plus"))
    summary = summarize_run(load_run(root), ReportConfig(resamples=200))
    assert summary.run_dir == str(root)
    moved = dataclasses.replace(summary, run_dir=read_summary(expected).run_dir)
    out = write_summary(tmp_path / "summary.json", moved)
    assert out.read_bytes() == expected.read_bytes()
