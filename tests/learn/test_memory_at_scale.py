"""Learners on a 3.5 M-cell map (487 × 187 × 39, the size of a real map at 0.08 m): a config
whose estimate does not fit is refused before any work, naming the part and what to change,
and the estimate is not below what a run was measured to take."""

from __future__ import annotations

import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tests.cli.test_errors import assert_usage_error, run_main

from uavnav.learn.config import train_config
from uavnav.learn.memory import training_memory_bytes
from uavnav.maps.grid import GridMap

SHAPE = (487, 187, 39)


@pytest.fixture(scope="module")
def big_map(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An empty map of the big shape (the estimate depends on the shape alone)."""
    path = tmp_path_factory.mktemp("big") / "big.npz"
    goal = tuple(s - 1 for s in SHAPE)
    GridMap(np.zeros(SHAPE, bool), start=(0, 0, 0), goal=goal, cell_size=(0.08,) * 3).save(path)
    return path


def _sets(*pairs: str) -> list[str]:
    return [arg for pair in pairs for arg in ("--set", pair)]


def test_a_one_hot_learner_on_the_big_map_is_refused_towards_the_patch(
    big_map: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    argv = ["train", str(big_map), "--variant", "proposed", "--out", str(out), "--no-progress"]
    code, stdout, err = run_main([*argv, *_sets("observation.kind=onehot")], capsys)
    line = assert_usage_error(code, stdout, err)
    assert "estimated" in line and "TiB" in line
    assert "observation.kind='onehot' reads 3.6e6 values" in line
    assert "observation.kind=patch" in line
    assert not out.exists()


def test_a_planner_generalist_of_the_big_shape_is_refused_before_any_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "gen"
    shape = "maps.shape=[487,187,39]"
    code, stdout, err = run_main(
        ["train-generalist", "--out", str(out), "--no-progress", *_sets(shape)], capsys
    )
    line = assert_usage_error(code, stdout, err)
    assert "train.learner.network='planner' plans on every cell" in line
    assert "GiB of value maps (256 maps" in line and "train.observation.kind=patch" in line
    assert not out.exists()


def test_the_estimate_counts_what_grows_with_the_map() -> None:
    coords = train_config("proposed")
    small = training_memory_bytes(coords, 3, grid_shape=(10, 10, 10))
    big = training_memory_bytes(coords, 3, grid_shape=SHAPE)
    cells = int(np.prod(SHAPE))
    # eval.json's greedy action field as JSON, the host's field: per cell, not per network
    assert big["eval_json"] >= 100 * cells and big["evaluation"] >= 24 * cells
    assert big["state"] == small["state"]  # coords: the network does not grow with the map
    plus = train_config("proposed-plus")
    planner = training_memory_bytes(plus, 3, n_maps=4, grid_shape=SHAPE)
    assert planner["value_maps"] == 4 * 4 * cells  # float32 V of every cell of every map
    assert planner["planning"] >= 40 * 4 * cells


MEASURE = """
import resource, sys
import jax.numpy as jnp
from uavnav.learn.config import train_config
from uavnav.learn.memory import network_input_size, training_memory_bytes
from uavnav.maps.grid import GridMap
from uavnav.jobs.train_run import train_run
grid = GridMap.load(sys.argv[1])
cfg = train_config(sys.argv[2], overrides=sys.argv[4:], episodes=2, seeds=[0, 1])
jnp.zeros(1).block_until_ready()
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
est = training_memory_bytes(cfg, network_input_size(cfg, grid.shape), grid_shape=grid.shape)
train_run(grid, cfg, sys.argv[3], progress=False)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - base, est["total"])
"""


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["proposed", "proposed-plus"])
def test_the_estimate_is_not_below_the_measured_peak(tmp_path: Path, variant: str) -> None:
    """Two seeds, two episodes on a 1.2 M-cell map, in a fresh interpreter: the peak RSS over
    the interpreter's (jax loaded, the map read) is within the estimate."""
    shape = (160, 160, 48)
    path = tmp_path / "map.npz"
    occ = np.zeros(shape, bool)
    occ[60:62, 20:, :40] = True  # a wall with a way round it
    GridMap(occ, start=(2, 80, 2), goal=(150, 80, 2), cell_size=(0.1,) * 3).save(path)
    overrides = ["mdp.max_steps=40", "learner.plan_iterations=16"]
    done = subprocess.run(
        [sys.executable, "-c", MEASURE, str(path), variant, str(tmp_path / "run"), *overrides],
        capture_output=True,
        text=True,
        check=True,
    )
    peak, estimate = (int(v) for v in done.stdout.split()[-2:])
    assert peak <= estimate, (peak, estimate)
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss > 0
