"""Statistical: the default generalist learns to plan detours it never saw (slow: ~1 minute)."""

from __future__ import annotations

from pathlib import Path

import pytest

from uavnav.jobs.held_out import evaluate_checkpoint
from uavnav.jobs.train_generalist import train_generalist
from uavnav.learn.generalist import generalist_config

CUPS = ["maps.structures=[cup,lid]", "maps.structure_prob=1", "maps.density=0.05"]


@pytest.mark.slow
def test_default_generalist_plans_around_held_out_cups(tmp_path: Path) -> None:
    """Issue goal, on one seed and 20 maps: the network alone ≥ 90 % success within 1.15× A*,
    ≥ 20 points above the best learning-free row."""
    run = train_generalist(generalist_config(), tmp_path / "gen", progress=False)
    result = evaluate_checkpoint(run, None, 20, map_overrides=CUPS)
    rows = {p["label"]: p["summary"] for p in result["policies"]}
    alone = rows["proposed (δ 0, network alone)"]
    rule = max(rows[k]["success_rate"] for k in ("rule only", "rule only + visit memory"))
    assert alone["success_rate"] >= 0.9
    assert alone["ratio"]["mean"] <= 1.15
    assert alone["success_rate"] >= rule + 0.2
