"""The flight record: compare's ``flight/<variant>.json`` (indented), ``uavnav fly``'s
``flight.json`` (one line) and ``uavnav navigate --fly``'s ``flight_seed{K}.json`` read, written
back byte for byte, and a malformed file refused by name. The fixtures were written before the
record existed, so equal bytes mean old run folders read and rewrite unchanged."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from uavnav.errors import RunFolderError
from uavnav.records.flight_file import (
    FlightRecord,
    read_flight,
    read_flights,
    write_compare_flights,
    write_flight,
    write_fly_flights,
)

FIXTURES = Path(__file__).parent / "fixtures"


@pytest.mark.parametrize(
    ("name", "write"),
    [("flight_compare.json", write_compare_flights), ("flight_fly.json", write_fly_flights)],
)
def test_a_list_of_flights_reads_and_writes_back_the_same_bytes(
    tmp_path: Path, name: str, write
) -> None:
    records = read_flights(FIXTURES / name, seeded=name == "flight_compare.json")
    assert records and all(isinstance(r, FlightRecord) for r in records)
    out = write(tmp_path / name, records)
    assert out.read_bytes() == (FIXTURES / name).read_bytes()
    assert read_flights(out, seeded=False) == records


def test_a_discovered_flight_reads_and_writes_back_the_same_bytes(tmp_path: Path) -> None:
    fixture = FIXTURES / "flight_navigate.json"
    record = read_flight(fixture)
    assert record.episode_outcome == "goal" and record.reached_goal
    assert record.replans is not None and record.replans == len(record.segments or []) - 1
    assert record.waypoints_cells is None and record.active_limit is None
    out = write_flight(tmp_path / "flight_seed0.json", record)
    assert out.read_bytes() == fixture.read_bytes()


def test_the_record_holds_the_file_s_quantities() -> None:
    compare, fly = (
        read_flights(FIXTURES / "flight_compare.json")[0],
        read_flights(FIXTURES / "flight_fly.json", seeded=False)[0],
    )
    assert (compare.label, compare.seed, fly.seed) == ("proposed-plus", 0, None)
    assert compare.grid_path[0].tolist() == [0, 0, 0] and compare.grid_path.dtype.kind == "i"
    assert len(compare.t) == len(compare.reference) == len(compare.flown)
    assert compare.reference.shape[1] == 3 and compare.disturbance is None
    assert compare.t[-1] == pytest.approx(compare.duration_s)
    assert compare.min_clearance_m is not None and compare.clearance_m is not None
    assert compare.true_map is None and compare.active_limit is not None


def test_fields_a_writer_sets_later_are_written_last_and_nulls_kept(tmp_path: Path) -> None:
    record = read_flights(FIXTURES / "flight_fly.json", seeded=False)[0]
    from dataclasses import replace

    marked = replace(record, true_map={"collision": False})
    keys = list(marked.to_json())
    assert keys[-1] == "true_map" and keys[1] == "seed" and marked.to_json()["seed"] is None
    assert np.array_equal(
        read_flights(write_fly_flights(tmp_path / "f.json", [marked]), seeded=False)[0].t, record.t
    )


def _written(tmp_path: Path, change) -> Path:
    data = json.loads((FIXTURES / "flight_compare.json").read_text())
    change(data)
    path = tmp_path / "flight.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.__setitem__(0, {"x": 1}), r"\[0\] lacks key\(s\)"),
        (lambda d: d[0].update(seed=None), "truncated or corrupt"),
        (lambda d: d[0].pop("rmse_m"), r"\[0\] lacks key\(s\) \['rmse_m'\]"),
        (lambda d: d[0].update(t=d[0]["t"][:-1]), "one entry per sample"),
        (lambda d: d[0].update(flown=[[1.0, 2.0]]), r"\.flown must be a non-empty list"),
        (lambda d: d[0].update(rmse_m="x"), "truncated or corrupt"),
    ],
)
def test_a_malformed_file_is_refused_naming_it(tmp_path: Path, change, message: str) -> None:
    path = _written(tmp_path, change)
    with pytest.raises(RunFolderError, match=message) as refused:
        read_flights(path)
    assert str(path) in str(refused.value)


def test_a_missing_corrupt_or_unlisted_file_is_refused_naming_it(tmp_path: Path) -> None:
    with pytest.raises(RunFolderError, match=r"flight\.json is missing"):
        read_flights(tmp_path / "flight.json")
    (tmp_path / "flight.json").write_text("[{")
    with pytest.raises(RunFolderError, match="is not valid JSON"):
        read_flights(tmp_path / "flight.json")
    (tmp_path / "flight.json").write_text("{}")
    with pytest.raises(RunFolderError, match="must hold a list of flight records"):
        read_flights(tmp_path / "flight.json")
    with pytest.raises(RunFolderError, match="must hold one flight record"):
        read_flight(_written(tmp_path, lambda d: None))
