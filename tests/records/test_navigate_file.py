"""navigate.json's record: read, written back byte for byte, and a malformed file refused by
name. The fixture was written by ``uavnav navigate --fly`` before the record existed, so equal
bytes mean old run folders read and rewrite unchanged."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from uavnav.errors import RunFolderError
from uavnav.records.navigate_file import NavigateFile, read_navigate, write_navigate

FIXTURE = Path(__file__).parent / "fixtures" / "navigate.json"


def test_the_file_reads_into_its_record_and_writes_back_the_same_bytes(tmp_path: Path) -> None:
    record = read_navigate(FIXTURE)
    assert isinstance(record, NavigateFile)
    out = write_navigate(tmp_path / "navigate.json", record)
    assert out.read_bytes() == FIXTURE.read_bytes()
    assert read_navigate(out) == record


def test_the_record_holds_the_file_s_quantities() -> None:
    record = read_navigate(FIXTURE)
    assert (record.policy, record.max_steps, record.learned, record.navigate) == (
        "rule",
        400,
        None,
        None,
    )
    assert record.sensor is not None and record.sensor["kind"] == "lidar"
    first = record.episodes[0]
    assert first.success and first.outcome == "goal" and first.oracle_steps == 9
    assert first.path is not None and first.steps == len(first.path) - 1
    assert first.steps_over_oracle == pytest.approx(11 / 9)
    assert first.decision_ms.max is not None and first.decision_ms.first is not None
    assert first.flight is not None and first.flight["file"] == "flight_seed0.json"
    assert record.flight is not None and record.flight["summary"]["flights"] == 2


def _written(tmp_path: Path, change) -> Path:
    data = json.loads(FIXTURE.read_text())
    change(data)
    path = tmp_path / "navigate.json"
    path.write_text(json.dumps(data, indent=1) + "\n")
    return path


def test_a_compare_row_and_an_older_episode_read_and_write_back(tmp_path: Path) -> None:
    def as_row(data: dict) -> None:
        """A compare row (``learned`` after the policy, no flight) of an older writer."""
        data.pop("flight")
        for e in data["episodes"]:
            for key in ("flight", "oracle_steps", "expansions", "path"):
                e.pop(key)
            e["decision_ms"].pop("first")
        rest = {k: data.pop(k) for k in list(data) if k not in ("map", "policy")}
        data.update(learned=True, **rest)

    path = _written(tmp_path, as_row)
    record = read_navigate(path)
    assert record.learned is True and record.flight is None
    assert record.episodes[0].path is None and record.episodes[0].decision_ms.first is None
    again = write_navigate(tmp_path / "again.json", record)
    assert again.read_bytes() == path.read_bytes()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.pop("episodes"), "must hold a JSON object with a list under 'episodes'"),
        (lambda d: d.update(episodes={}), "a list under 'episodes'"),
        (lambda d: d["episodes"][1].pop("replans"), r"episodes\[1\] lacks key\(s\) \['replans'\]"),
        (lambda d: d["episodes"][0].update(decision_ms=1.0), "truncated or corrupt"),
    ],
)
def test_a_malformed_file_is_refused_naming_it(tmp_path: Path, change, message: str) -> None:
    path = _written(tmp_path, change)
    with pytest.raises(RunFolderError, match=message) as refused:
        read_navigate(path)
    assert str(path) in str(refused.value)


def test_a_missing_or_corrupt_file_is_refused_naming_it(tmp_path: Path) -> None:
    with pytest.raises(RunFolderError, match=r"navigate\.json is missing"):
        read_navigate(tmp_path / "navigate.json")
    shutil.copy(FIXTURE, tmp_path / "navigate.json")
    with (tmp_path / "navigate.json").open("a") as fh:
        fh.write("{")
    with pytest.raises(RunFolderError, match="is not valid JSON"):
        read_navigate(tmp_path / "navigate.json")
