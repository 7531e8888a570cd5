"""Fingerprint of a short proposed-plus training run: the default planner must not change.

Trains ``train_config("proposed-plus", episodes=40, seeds=(0, 1))`` on the ``paper`` map and
prints a SHA-256 of every leaf of the trained parameters and metrics. Run it on two checkouts
(``PYTHONPATH=<checkout>/src``) and compare the lines: equal means bit for bit the same run.

Run: ``PYTHONPATH=src .venv/bin/python bench/plan_hash.py``.
"""

from __future__ import annotations

import hashlib

import jax
import numpy as np

from uavnav.learn.bank import map_bank
from uavnav.learn.config import train_config
from uavnav.learn.initial_state import seed_keys
from uavnav.learn.train import make_train
from uavnav.maps.sources import load_map


def main() -> None:
    cfg = train_config("proposed-plus", episodes=40, seeds=(0, 1))
    state = make_train(cfg, map_bank(load_map("paper"))).train(seed_keys(cfg.seeds))
    digest = hashlib.sha256()
    for leaf in jax.tree.leaves((state.params, state.metrics)):
        digest.update(np.asarray(leaf).tobytes())
    print(f"proposed-plus paper 40 episodes seeds 0,1: {digest.hexdigest()}")


if __name__ == "__main__":
    main()
