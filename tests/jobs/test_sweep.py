from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from uavnav.errors import ConfigError, MapError, RunFolderError
from uavnav.jobs.sweep import load_sweep, parse_sweep, run_sweep, sweep_cells
from uavnav.jobs.sweep_ray import ray_available  # noqa: F401  (the skipif conditions below)
from uavnav.maps.generate import RandomMapConfig, generate

TINY_SET = [
    "learner.buffer_size=256",
    "learner.batch_size=16",
    "learner.learning_starts=32",
    "learner.hidden=[16]",
    "mdp.max_steps=20",
]


def _base() -> dict:
    return {"variants": ["dqn-er"], "seeds": [0, 1], "maps": ["paper"], "episodes": 5}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"learners": ["dqn"]}, r"unknown config key\(s\) \['learners'\]"),
        ({"set": "learner.hidden=[16,16]"}, "set must be a list of key=value strings"),
        ({"grid": {"learner.gamma": 0.9}}, "grid.learner.gamma must be a non-empty list"),
        ({"seeds": []}, "seeds must be a non-empty list"),
        ({"variants": []}, "variants must be a non-empty list"),
        ({"variants": ["dqnn"]}, "unknown variant 'dqnn'"),
        ({"grid": {"learner.learning_rate": []}}, "grid.learner.learning_rate must be a non-empty"),
        ({"grid": {"seeds": [1, 2]}}, "axis of its own"),
        ({"episodes": 0}, "episodes must be an integer ≥ 1"),
        ({"seeds": [0, 0]}, "distinct"),
    ],
)
def test_sweep_config_errors(change: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_sweep({**_base(), **change})


def test_unknown_grid_field_and_bad_map_fail_before_work(tmp_path: Path) -> None:
    bad_key = parse_sweep({**_base(), "grid": {"learner.lr": [1e-3]}})
    with pytest.raises(ConfigError, match=r"learner\.lr"):
        run_sweep(bad_key, tmp_path / "a")
    with pytest.raises(MapError, match=r"nowhere\.npz"):
        run_sweep(parse_sweep({**_base(), "maps": ["nowhere.npz"]}), tmp_path / "b")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_cells_are_the_full_product_with_params_applied() -> None:
    sweep = parse_sweep(
        {
            **_base(),
            "variants": ["dqn-er", "proposed"],
            "grid": {"learner.learning_rate": [1e-3, 3e-4], "learner.tiebreak_delta": [0.5]},
            "set": TINY_SET,
        }
    )
    cells, _ = sweep_cells(sweep)
    assert len(cells) == 4 and len({c.name for c in cells}) == 4
    lrs = sorted((c.variant, c.config.learner.learning_rate) for c in cells)
    assert lrs == [("dqn-er", 3e-4), ("dqn-er", 1e-3), ("proposed", 3e-4), ("proposed", 1e-3)]
    assert all(c.config.learner.buffer_size == 256 and c.config.seeds == (0, 1) for c in cells)
    assert {c.config.learner.replay for c in cells} == {"uniform", "prioritized"}


def _tiny_sweep_file(tmp_path: Path, rates: tuple[float, ...] = (1e-3, 3e-4)) -> Path:
    generate(RandomMapConfig(shape=(5, 5, 2), density=0.1), 7).save(tmp_path / "tiny.npz")
    path = tmp_path / "sweep.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "variants": ["dqn-er"],
                "seeds": [0, 1],
                "maps": [str(tmp_path / "tiny.npz")],
                "grid": {"learner.learning_rate": list(rates)},
                "episodes": 6,
                "set": TINY_SET,
            }
        )
    )
    return path


@pytest.mark.slow
def test_tiny_sweep_end_to_end_and_resume(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from uavnav.cli import app

    config = _tiny_sweep_file(tmp_path)
    out = tmp_path / "sweep"
    result = CliRunner().invoke(app, ["sweep", str(config), "--out", str(out)])
    assert result.exit_code == 0, result.output
    with open(out / "results.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2 * 2  # two learning rates × two seeds
    assert list(rows[0]) == [
        "cell", "variant", "map", "learner.learning_rate", "seed",
        "final_success_rate", "greedy_success", "greedy_steps", "astar_steps",
    ]  # fmt: skip
    assert {float(r["learner.learning_rate"]) for r in rows} == {1e-3, 3e-4}
    assert all(r["map"] == "tiny" and int(r["astar_steps"]) >= 1 for r in rows)
    assert (out / "results.png").stat().st_size > 1000
    evals = sorted((out / "cells").glob("*/eval.json"))
    stamps = [p.stat().st_mtime_ns for p in evals]
    assert len(evals) == 2
    # Rerunning resumes: finished cells are skipped, the table is the same.
    before = (out / "results.csv").read_text()
    run_sweep(load_sweep(config), out)
    assert [p.stat().st_mtime_ns for p in evals] == stamps
    assert (out / "results.csv").read_text() == before
    # Another sweep in the same folder is refused without --force.
    with pytest.raises(RunFolderError, match="config differs"):
        run_sweep(load_sweep(config, ["learner.gamma=0.9"]), out)


@pytest.mark.slow
@pytest.mark.skipif("not ray_available()", reason="ray[tune] (uavnav[ray] extra) is not installed")
def test_tiny_sweep_on_local_ray_gives_the_same_table(tmp_path: Path) -> None:
    config = _tiny_sweep_file(tmp_path)
    local = run_sweep(load_sweep(config), tmp_path / "local")
    on_ray = run_sweep(load_sweep(config), tmp_path / "ray", backend="ray")
    assert on_ray == local  # same cells, same seeds: the same numbers
    assert (tmp_path / "ray" / "ray").is_dir()  # the Tune experiment, restorable


@pytest.mark.slow
@pytest.mark.skipif("not ray_available()", reason="ray[tune] (uavnav[ray] extra) is not installed")
def test_a_killed_ray_sweep_is_restored_and_gives_the_same_table(tmp_path: Path) -> None:
    # Kill the whole sweep (driver and its local Ray cluster) once a first cell has finished
    # and Tune has saved a restorable experiment; rerunning restores it (Tuner.restore) and the
    # table equals a local run's. Four cells: Tune runs at most one per core, so cells are still
    # to run when the first one's files appear.
    from ray import tune

    config = _tiny_sweep_file(tmp_path, rates=(1e-3, 5e-4, 3e-4, 1e-4))
    local = run_sweep(load_sweep(config), tmp_path / "local")
    out = tmp_path / "ray"
    script = (
        "from uavnav.jobs.sweep import load_sweep, run_sweep; "
        f"run_sweep(load_sweep({str(config)!r}), {str(out)!r}, backend='ray')"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while not (
            list(out.glob("cells/*/eval.json")) and tune.Tuner.can_restore(str(out / "ray"))
        ):
            assert proc.poll() is None, "the sweep ended before it could be killed"
            assert time.monotonic() < deadline, "no finished cell within 240 s"
            time.sleep(0.2)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert len(list(out.glob("cells/*/eval.json"))) < len(sweep_cells(load_sweep(config))[0])
    assert run_sweep(load_sweep(config), out, backend="ray") == local


@pytest.mark.slow
def test_cells_in_two_workers_equal_cells_in_turn(tmp_path: Path) -> None:
    """The local backend with two worker processes: every cell's files, bit for bit."""
    config = _tiny_sweep_file(tmp_path)
    in_turn = run_sweep(load_sweep(config), tmp_path / "one", workers=1)
    in_workers = run_sweep(load_sweep(config), tmp_path / "two", workers=2)
    assert in_workers == in_turn
    assert (tmp_path / "one/results.csv").read_bytes() == (
        tmp_path / "two/results.csv"
    ).read_bytes()
    cells = sorted(p.name for p in (tmp_path / "one" / "cells").iterdir())
    assert len(cells) == 2
    for cell in cells:
        for name in ("eval.json", "metrics.csv", "checkpoints/state.npz"):
            one = (tmp_path / "one" / "cells" / cell / name).read_bytes()
            assert one == (tmp_path / "two" / "cells" / cell / name).read_bytes(), (cell, name)


def test_workers_below_one_are_refused_before_work(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="workers must be"):
        run_sweep(load_sweep(_tiny_sweep_file(tmp_path)), tmp_path / "s", workers=0)
    assert not (tmp_path / "s").exists()
