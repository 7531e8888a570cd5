"""Checkpoints: a state comes back exactly, and one of another layout is refused by name."""

from __future__ import annotations

from pathlib import Path

import jax
import numpy as np
import pytest

from uavnav.errors import RunFolderError
from uavnav.learn.bank import map_bank
from uavnav.learn.checkpoint import load_state, save_state
from uavnav.learn.config import train_config
from uavnav.learn.initial_state import seed_keys
from uavnav.learn.train import make_train

from .tiny import TINY_OVERRIDES, empty_grid


def _init(variant: str, hidden: str = "[8]"):
    cfg = train_config(variant, overrides=[*TINY_OVERRIDES, f"learner.hidden={hidden}"], seeds=[0])
    return make_train(cfg, map_bank(empty_grid())).init(seed_keys(cfg.seeds))


@pytest.mark.slow
def test_a_state_round_trips_exactly(tmp_path: Path) -> None:
    state = _init("proposed")
    back = load_state(save_state(tmp_path / "s.npz", state), _init("proposed"))
    for a, b in zip(jax.tree.leaves(state), jax.tree.leaves(back), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_another_layout_is_refused_with_the_reason(tmp_path: Path) -> None:
    path = save_state(tmp_path / "s.npz", _init("dqn"))  # no replay buffer: fewer arrays
    with pytest.raises(RunFolderError, match=r"arrays, this config needs .*another uavnav version"):
        load_state(path, _init("proposed"))
    path = save_state(tmp_path / "w.npz", _init("proposed", "[16]"))  # same count, other shapes
    with pytest.raises(RunFolderError, match=r"array 0 is float32\[1, \d+, 16\]"):
        load_state(path, _init("proposed"))
