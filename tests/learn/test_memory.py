"""The memory estimate of a training run, and the refusal of runs that would not fit."""

from __future__ import annotations

import time
from pathlib import Path

import jax
import pytest

from uavnav.errors import ConfigError
from uavnav.learn import memory
from uavnav.learn.bank import map_bank
from uavnav.learn.config import train_config
from uavnav.learn.initial_state import seed_keys
from uavnav.learn.memory import (
    FALLBACK_MEMORY_BYTES,
    MEMORY_FRACTION,
    check_training_memory,
    memory_limit_bytes,
    training_memory_bytes,
)
from uavnav.learn.train import make_train

from .tiny import TINY_OVERRIDES, empty_grid


@pytest.mark.parametrize("variant", ["dqn", "dqn-er", "proposed"])
def test_estimate_matches_the_bytes_of_the_initial_state(variant: str) -> None:
    cfg = train_config(variant, overrides=[*TINY_OVERRIDES, "learner.hidden=[48,32]"], seeds=[3, 4])
    grid = empty_grid()
    state = make_train(cfg, map_bank(grid)).init(seed_keys(cfg.seeds))
    actual = sum(x.nbytes for x in jax.tree.leaves(state))
    est = training_memory_bytes(cfg, cfg.observation.size(grid.shape), grid_shape=grid.shape)
    # the state part is the pytree, give or take its few scalars
    assert actual * 0.98 <= est["state"] <= actual * 1.02
    # the whole run: the state twice while the loop runs, plus the update's temporaries
    arrays = est["total"] - est["runtime"]  # the compiled programs are not the state's
    assert 2 * actual <= arrays <= 5 * actual
    loop = sum(est[k] for k in ("loop_copy", "update", "batch", "step", "planning"))
    after = est["evaluation"] + est["eval_json"]
    assert arrays == est["maps"] + est["state"] + max(loop, after)


def test_estimate_grows_with_seeds_buffer_and_network() -> None:
    base = train_config("proposed")
    small = training_memory_bytes(base, 3)
    four = training_memory_bytes(base, 3, 4)
    arrays = small["total"] - small["runtime"]
    assert four["total"] - four["runtime"] == pytest.approx(4 * arrays, 0.01)
    big = train_config("proposed", overrides=["learner.buffer_size=65536"])
    assert training_memory_bytes(big, 3)["replay"] == 4 * small["replay"]
    none = train_config("dqn")
    assert training_memory_bytes(none, 3)["replay"] == 0


def test_normal_runs_are_never_refused() -> None:
    from uavnav.learn.generalist import generalist_config

    sixteen = train_config("proposed", seeds=list(range(16)))
    est = check_training_memory(sixteen, 3, grid_shape=(10, 10, 10))
    # the paper's setting: well under 100 MiB besides the compiled programs
    assert est["total"] - est["runtime"] < 100 * 2**20
    gen = generalist_config(train={"seeds": list(range(16))})
    shape = gen.maps.shape
    est = check_training_memory(
        gen.train, gen.train.observation.size(shape), n_maps=gen.train_maps, grid_shape=shape
    )
    # 16 planners on 256 maps: one planning pass over all of them is most of it (750 MiB)
    assert est["total"] - est["runtime"] < 2 * 2**30
    assert memory_limit_bytes() >= 2**30  # any machine that runs the tests


@pytest.mark.parametrize(
    ("override", "field", "cause"),
    [
        ("learner.hidden=[50000,50000]", "learner.hidden=[50000, 50000]", "makes 2.5e9 weights"),
        ("learner.buffer_size=1073741824", "learner.buffer_size=1073741824", "of replay buffer"),
    ],
)
def test_huge_configs_are_refused_before_anything_is_allocated(
    override: str, field: str, cause: str
) -> None:
    cfg = train_config("proposed", overrides=[override], episodes=10)
    start = time.perf_counter()
    with pytest.raises(ConfigError) as info:
        make_train(cfg, map_bank(empty_grid()))
    assert time.perf_counter() - start < 2.0  # nothing compiled, nothing allocated
    message = str(info.value)
    assert field in message and cause in message
    assert "estimated" in message and "GiB" in message and "limit" in message
    assert "MEMORY_FRACTION" in message


def test_limit_is_a_fraction_of_the_machine_with_a_fallback(monkeypatch) -> None:
    assert memory_limit_bytes() == int(MEMORY_FRACTION * memory.machine_memory_bytes())

    def broken(name: str) -> int:
        raise ValueError(name)

    monkeypatch.setattr(memory.os, "sysconf", broken)
    monkeypatch.setattr(memory, "CGROUP_LIMIT_FILES", ())
    assert memory.machine_memory_bytes() == FALLBACK_MEMORY_BYTES


def test_an_explicit_limit_names_the_dominant_field() -> None:
    cfg = train_config("proposed", episodes=10)
    est = training_memory_bytes(cfg, 3)
    check_training_memory(cfg, 3, limit=est["total"])
    with pytest.raises(ConfigError, match=r"learner\.buffer_size=16384 makes"):
        check_training_memory(cfg, 3, limit=est["total"] - 1)
    long_run = train_config("proposed", episodes=50_000_000)
    with pytest.raises(ConfigError, match=r"episodes=50000000 makes .* per-episode metrics"):
        check_training_memory(long_run, 3, limit=2**30)


def test_train_run_refuses_before_opening_the_folder(tmp_path: Path) -> None:
    from uavnav.jobs.train_run import train_run

    cfg = train_config("proposed", overrides=["learner.hidden=[50000,50000]"], episodes=10)
    with pytest.raises(ConfigError, match=r"learner\.hidden=\[50000, 50000\]"):
        train_run(empty_grid(), cfg, tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()


def test_train_generalist_refuses_with_the_generalist_field_name(tmp_path: Path) -> None:
    from uavnav.jobs.train_generalist import train_generalist
    from uavnav.learn.generalist import generalist_config

    cfg = generalist_config(overrides=["train.learner.buffer_size=1073741824"])
    with pytest.raises(ConfigError, match=r"train\.learner\.buffer_size=1073741824 makes"):
        train_generalist(cfg, tmp_path / "gen", progress=False)
    assert not (tmp_path / "gen").exists()


def test_cli_prints_one_line_and_exits_2(tmp_path: Path, capsys) -> None:
    from uavnav.cli import main

    out = tmp_path / "x"
    args = ["train", "paper", "--set", "learner.hidden=[50000,50000]", "--episodes", "10"]
    with pytest.raises(SystemExit) as info:
        main([*args, "--out", str(out), "--no-progress"])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: training would need an estimated")
    assert "learner.hidden=[50000, 50000] makes 2.5e9 weights" in err
    assert "Traceback" not in err and len(err.splitlines()) == 1
    assert not out.exists()
