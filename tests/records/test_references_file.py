"""references.json's record: read, written back byte for byte, and a malformed file refused by
name. The fixture was written by compare's writer before the record existed, so equal bytes mean
old run folders read and rewrite unchanged."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from uavnav.errors import RunFolderError
from uavnav.records.references_file import (
    MdpPlanningReference,
    ReferencesFile,
    read_references,
    write_references,
)

FIXTURE = Path(__file__).parent / "fixtures" / "references.json"


def test_the_file_reads_into_its_record_and_writes_back_the_same_bytes(tmp_path: Path) -> None:
    record = read_references(FIXTURE)
    assert isinstance(record, ReferencesFile)
    out = write_references(tmp_path / "references.json", record)
    assert out.read_bytes() == FIXTURE.read_bytes()
    assert read_references(out) == record


def test_the_record_holds_the_file_s_quantities() -> None:
    record = read_references(FIXTURE)
    assert (record.astar.steps, record.astar.length, record.astar.grid_length) == (9, 7.242641, 9.0)
    assert record.anyangle.waypoints.shape == (4, 3)
    assert set(record.rules()) == {"rule", "rule_memory"}
    rule = record.rules()["rule"]
    assert rule.success and rule.outcome == "goal" and rule.cells is not None
    assert rule.steps == len(rule.cells) - 1 and rule.cells.dtype.kind == "i"
    plan = record.mdp_planning
    assert isinstance(plan, MdpPlanningReference)
    assert (plan.gamma, plan.sweeps, plan.converged, plan.steps) == (0.99, 10, True, 9)


def _written(tmp_path: Path, change) -> Path:
    data = json.loads(FIXTURE.read_text())
    change(data)
    path = tmp_path / "references.json"
    path.write_text(json.dumps(data))
    return path


def test_an_older_file_without_the_roll_outs_reads(tmp_path: Path) -> None:
    def old(data: dict) -> None:
        for name in ("rule", "rule_memory", "mdp_planning"):
            del data[name]
        for name in ("astar", "anyangle"):
            del data[name]["grid_length"]

    record = read_references(_written(tmp_path, old))
    assert record.rules() == {} and record.mdp_planning is None
    assert record.astar.grid_length is None
    assert json.loads(write_references(tmp_path / "again.json", record).read_text()) == json.loads(
        (tmp_path / "references.json").read_text()
    )


def test_a_roll_out_that_never_arrives_keeps_only_its_outcome(tmp_path: Path) -> None:
    failed = {"success": False, "steps": 100, "outcome": "timeout", "gamma": 0.9}
    record = read_references(_written(tmp_path, lambda d: d.update(mdp_planning=failed)))
    plan = record.mdp_planning
    assert plan is not None and plan.cells is None and plan.sweeps is None
    assert plan.to_json() == failed


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.pop("astar"), r"must hold 'astar': \{steps, length, waypoints\}"),
        (lambda d: d["anyangle"].pop("length"), "must hold 'anyangle'"),
        (lambda d: d["astar"].update(waypoints=[1, 2]), r"astar\.waypoints must be a non-empty"),
        (lambda d: d["rule"].pop("success"), r"'rule' must hold \{success, steps, \.\.\.\}"),
        (lambda d: d.update(rule_memory=[1]), "'rule_memory' must hold"),
        (lambda d: d["rule"].update(cells=[[0, 0]]), r"rule\.cells must be a non-empty"),
        (lambda d: d["mdp_planning"].pop("gamma"), r"'mdp_planning' must hold \{success, steps,"),
        (lambda d: d["astar"].update(steps="nine"), "truncated or corrupt"),
    ],
)
def test_a_malformed_file_is_refused_naming_it(tmp_path: Path, change, message: str) -> None:
    path = _written(tmp_path, change)
    with pytest.raises(RunFolderError, match=message) as refused:
        read_references(path)
    assert str(path) in str(refused.value)


def test_a_missing_or_corrupt_file_is_refused_naming_it(tmp_path: Path) -> None:
    with pytest.raises(RunFolderError, match=r"references\.json is missing"):
        read_references(tmp_path / "references.json")
    shutil.copy(FIXTURE, tmp_path / "references.json")
    with (tmp_path / "references.json").open("a") as fh:
        fh.write("{")
    with pytest.raises(RunFolderError, match="is not valid JSON"):
        read_references(tmp_path / "references.json")


def test_compare_writes_the_file_the_record_reads(tmp_path: Path) -> None:
    from uavnav.jobs.compare import references
    from uavnav.maps.detours import detour

    record = references(detour())
    path = write_references(tmp_path / "references.json", record)
    again = read_references(path)
    assert again == record and np.array_equal(again.astar.waypoints, record.astar.waypoints)
