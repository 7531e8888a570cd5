"""eval.json's record: read, written back byte for byte, and a malformed file refused by name.

The fixtures were written by the writer before the records existed (``write_json`` of the
evaluation dict), so equal bytes mean old run folders read and rewrite unchanged."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from uavnav.errors import RunFolderError
from uavnav.records.eval_file import EvalFile, read_eval, write_eval

FIXTURES = Path(__file__).parent / "fixtures"


@pytest.mark.parametrize("name", ["eval.json", "eval_sensor.json"])
def test_a_file_reads_into_its_record_and_writes_back_the_same_bytes(
    name: str, tmp_path: Path
) -> None:
    record = read_eval(FIXTURES / name, (5, 5, 3))
    assert isinstance(record, EvalFile)
    out = write_eval(tmp_path / "eval.json", record)
    assert out.read_bytes() == (FIXTURES / name).read_bytes()
    assert read_eval(out, (5, 5, 3)) == record


def test_the_record_holds_the_file_s_quantities() -> None:
    record = read_eval(FIXTURES / "eval.json", (5, 5, 3))
    first = record.by_seed()[0]
    assert (record.variant, record.astar_steps, record.sensor) == ("proposed-plus", 9, None)
    assert first.success and first.outcome == "goal" and first.steps == len(first.path) - 1
    assert first.greedy_actions is not None and first.greedy_actions.shape == (5, 5, 3)
    assert record.learning_vs_rule is not None
    assert record.learning_vs_rule.rule_agreement == pytest.approx((1 / 3, 1.0))
    assert [p.delta for p in record.learning_vs_rule.delta_probe] == [0.0, 0.5]
    sensing = read_eval(FIXTURES / "eval_sensor.json", (5, 5, 3))
    assert sensing.sensor is not None and sensing.sensor["kind"] == "lidar"
    assert all(s.greedy_actions is None for s in sensing.seeds)


def _broken(tmp_path: Path, change) -> Path:
    data = json.loads((FIXTURES / "eval.json").read_text())
    change(data)
    path = tmp_path / "eval.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.pop("seeds"), "must hold a non-empty list under 'seeds'"),
        (lambda d: d["seeds"][1].pop("outcome"), r"seeds\[1\] lacks key\(s\) \['outcome'\]"),
        (lambda d: d["seeds"][0].update(outcome="lost"), "outcome 'lost', expected goal"),
        (lambda d: d["seeds"][0].update(greedy_actions=[[1]]), "greedy_actions has shape"),
        (lambda d: d["seeds"][0].update(path=[1, 2]), "list of \\[x, y, z\\] triples"),
        (lambda d: d["learning_vs_rule"].pop("delta_probe"), "learning_vs_rule must hold"),
        (lambda d: d["learning_vs_rule"]["learned_only"].pop(), "another number of seeds"),
        (lambda d: d["learning_vs_rule"]["learned_only"][0].pop("steps"), "truncated or corrupt"),
    ],
)
def test_a_malformed_file_is_refused_naming_it(tmp_path: Path, change, message: str) -> None:
    path = _broken(tmp_path, change)
    with pytest.raises(RunFolderError, match=message) as refused:
        read_eval(path, (5, 5, 3))
    assert str(path) in str(refused.value)


def test_a_missing_or_corrupt_file_is_refused_naming_it(tmp_path: Path) -> None:
    with pytest.raises(RunFolderError, match=r"eval\.json is missing"):
        read_eval(tmp_path / "eval.json")
    shutil.copy(FIXTURES / "eval.json", tmp_path / "eval.json")
    with (tmp_path / "eval.json").open("a") as fh:
        fh.write("{")
    with pytest.raises(RunFolderError, match="is not valid JSON"):
        read_eval(tmp_path / "eval.json")


def test_without_a_map_shape_the_action_field_is_optional(tmp_path: Path) -> None:
    path = _broken(tmp_path, lambda d: [s.pop("greedy_actions") for s in d["seeds"]])
    assert all(s.greedy_actions is None for s in read_eval(path).seeds)
    with pytest.raises(RunFolderError, match="lacks key"):
        read_eval(path, (5, 5, 3))
    assert np.array_equal(read_eval(path).seeds[0].path[0], [0, 0, 0])
