from __future__ import annotations

import json
import shutil
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.errors import ConfigError, MapError, RunFolderError
from uavnav.jobs.held_out import evaluate_checkpoint, write_evaluation
from uavnav.learn.bank import map_bank
from uavnav.learn.config import train_config
from uavnav.learn.evaluate import greedy_rollout
from uavnav.learn.networks import Dense
from uavnav.learn.policy import load_policy
from uavnav.learn.rollout import greedy_rollouts
from uavnav.maps.generate import RandomMapConfig
from uavnav.maps.grid import GridMap
from uavnav.maps.held_out import HELD_OUT_SEED_BASE, held_out_distribution, held_out_maps
from uavnav.mdp import core


def _always(action: int, obs_size: int) -> tuple[Dense, ...]:
    """A network whose Q-values prefer ``action`` in every state."""
    bias = np.zeros(6, np.float32)
    bias[action] = 1.0
    return (Dense(w=jnp.zeros((1, obs_size, 6)), b=jnp.asarray(bias)[None]),)


def test_hand_worked_rollouts_goal_obstacle_timeout() -> None:
    cfg = train_config("dqn-er", overrides=["observation.kind=patch", "mdp.max_steps=7"])
    occ = np.zeros((5, 2, 2), dtype=bool)
    blocked = occ.copy()
    blocked[2, 0, 0] = True
    grids = [
        GridMap(occ, start=(0, 0, 0), goal=(4, 0, 0)),  # +row reaches it in 4 moves
        GridMap(blocked, start=(0, 0, 0), goal=(4, 0, 0)),  # hits (2, 0, 0) on move 2
        GridMap(occ, start=(0, 0, 0), goal=(4, 1, 0)),  # stuck against the edge at row 4
    ]
    batch = greedy_rollouts(_always(0, cfg.observation.size((5, 2, 2))), map_bank(grids), cfg)
    assert batch.outcome.tolist() == [
        [core.OUTCOME_GOAL, core.OUTCOME_OBSTACLE, core.OUTCOME_TIMEOUT]
    ]
    assert batch.steps.tolist() == [[4, 2, 7]]
    assert batch.paths[0, 0, :5].tolist() == [[r, 0, 0] for r in range(5)]
    assert batch.paths[0, 2, -1].tolist() == [4, 0, 0]


@pytest.mark.slow
def test_vectorised_rollout_matches_the_one_map_loop(tiny_generalist: Path) -> None:
    policy = load_policy(tiny_generalist)
    grids = held_out_maps(RandomMapConfig(shape=(6, 6, 3), density=0.1), 5)
    batch = greedy_rollouts(policy.params, map_bank(grids), policy.config)
    for s in range(len(policy.config.seeds)):
        params = tuple(Dense(layer.w[s], layer.b[s]) for layer in policy.params)
        for m, grid in enumerate(grids):
            ref = greedy_rollout(params, grid, policy.config)
            assert batch.steps[s, m] == ref.steps
            assert core.OUTCOME_NAMES[batch.outcome[s, m]] == ref.outcome
            assert np.array_equal(batch.paths[s, m, : ref.steps + 1], ref.path)


@pytest.mark.slow
def test_evaluation_is_deterministic_and_never_beats_astar(
    tiny_generalist: Path, tmp_path: Path
) -> None:
    first = evaluate_checkpoint(tiny_generalist, None, 6, map_overrides=["maps.density=0.05"])
    second = evaluate_checkpoint(tiny_generalist, None, 6, map_overrides=["maps.density=0.05"])
    policy = first["policies"][1]
    assert policy["episodes"] == second["policies"][1]["episodes"]
    assert first["maps"]["config"]["shape"] == [6, 6, 3]  # the run's training shape
    assert first["maps"]["seeds"] == [HELD_OUT_SEED_BASE, HELD_OUT_SEED_BASE + 6]
    assert len(policy["episodes"]) == 2 * 6  # two seeds × six maps
    for e in policy["episodes"]:
        if e["outcome"] == "goal":
            assert e["steps"] >= e["astar_steps"] and e["ratio"] >= 1.0
        assert e["map_seed"] >= HELD_OUT_SEED_BASE
    s = policy["summary"]
    outcomes = [e["outcome"] for e in policy["episodes"]]
    assert s["success_rate"] == outcomes.count("goal") / 12
    assert s["collision_rate"] == outcomes.count("obstacle") / 12
    assert s["timeout_rate"] == outcomes.count("timeout") / 12
    astar = first["policies"][0]["summary"]
    assert astar["success_rate"] == 1.0 and astar["ratio"]["mean"] == 1.0
    json_path, png = write_evaluation(first, tmp_path / "eval.json")
    assert json.loads(json_path.read_text())["maps"]["count"] == 6
    assert png.stat().st_size > 1000


@pytest.mark.slow
def test_coords_baseline_is_evaluated_on_the_same_maps(
    tiny_generalist: Path, tmp_path: Path
) -> None:
    from uavnav.jobs.train_run import train_run
    from uavnav.maps.generate import generate

    cfg = train_config(
        "dqn-er",
        overrides=["learner.buffer_size=256", "learner.batch_size=16", "mdp.max_steps=20"],
        episodes=10,
    )
    grid = generate(RandomMapConfig(shape=(6, 6, 3), density=0.1), 3)
    train_run(grid, cfg, tmp_path / "coords", progress=False)
    result = evaluate_checkpoint(tiny_generalist, None, 4, baseline=tmp_path / "coords")
    labels = [p["label"] for p in result["policies"]]
    # dqn-er has no tie-break, so no "+ visit memory" row (the memory would change nothing).
    assert labels == [
        "astar",
        "proposed",
        "proposed + visit memory",
        "proposed (δ 0, network alone)",
        "proposed (δ 0, network alone) + visit memory",
        "dqn-er (one map)",
        "rule only",
        "rule only + visit memory",
    ]
    baseline = result["policies"][5]
    assert baseline["observation"]["kind"] == "coords"
    assert [e["map_seed"] for e in baseline["episodes"]] == list(range(*result["maps"]["seeds"]))
    assert [e["astar_steps"] for e in baseline["episodes"]] == result["maps"]["astar_steps"]


@pytest.mark.slow
def test_checkpoint_of_another_encoding_is_refused(tiny_generalist: Path, tmp_path: Path) -> None:
    from uavnav.jobs.train_run import train_run
    from uavnav.maps.generate import generate

    cfg = train_config(
        "proposed",
        overrides=["learner.buffer_size=256", "learner.batch_size=16"],
        episodes=2,
        seeds=[0, 1],
    )
    grid = generate(RandomMapConfig(shape=(6, 6, 3), density=0.1), 3)
    train_run(grid, cfg, tmp_path / "coords", progress=False)
    forged = tmp_path / "forged"
    shutil.copytree(tiny_generalist, forged)
    shutil.copy(tmp_path / "coords/checkpoints/state.npz", forged / "checkpoints/state.npz")
    with pytest.raises(RunFolderError, match=r"size 3 \(coords\).*another encoding"):
        evaluate_checkpoint(forged, None, 2)


@pytest.mark.slow
def test_checkpoint_of_another_version_is_refused(tiny_generalist: Path, tmp_path: Path) -> None:
    old = tmp_path / "old"
    shutil.copytree(tiny_generalist, old)
    manifest = json.loads((old / "manifest.json").read_text())
    manifest["versions"]["uavnav"] = "0.0.1"
    (old / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(RunFolderError, match=r"uavnav 0\.0\.1"):
        load_policy(old)


def test_held_out_distribution_layers_yaml_then_set(tmp_path: Path) -> None:
    base = RandomMapConfig(shape=(6, 6, 3), density=0.1)
    cfg = held_out_distribution(None, base, ["maps.shape=[8,7,3]", "maps.density=0.3"])
    assert cfg.shape == (8, 7, 3) and cfg.density == 0.3
    spec = tmp_path / "maps.yaml"
    spec.write_text("source: random\nseed: 4\nshape: [5, 5, 2]\ndensity: 0.2\n")
    from_yaml = held_out_distribution(str(spec), base)
    assert from_yaml.shape == (5, 5, 2) and from_yaml.density == 0.2
    # --set lies over the YAML, which lies over the run's training maps.
    both = held_out_distribution(str(spec), base, ["maps.density=0.05"])
    assert both.shape == (5, 5, 2) and both.density == 0.05
    assert held_out_distribution(None, base) == base


def test_held_out_distribution_refuses_the_old_mini_language_and_other_keys() -> None:
    base = RandomMapConfig(shape=(6, 6, 3))
    with pytest.raises(MapError, match=r"--set 'maps\.shape=\[20,20,10\]' --set maps\.density"):
        held_out_distribution("shape=[8,7,3],density=0.3", base)
    with pytest.raises(MapError, match="RandomMapConfig YAML"):
        held_out_distribution("dense", base)
    with pytest.raises(ConfigError, match=r"maps\.KEY=VALUE .* got learner"):
        held_out_distribution(None, base, ["learner.l2=0.1"])
    with pytest.raises(
        ConfigError, match=r"^--set maps\.density=0\.9: density must be in \[0, 0\.6\]"
    ):
        held_out_distribution(None, base, ["maps.density=0.9"])


def test_a_spec_without_solvable_maps_fails_before_work() -> None:
    cfg = held_out_distribution(
        None,
        None,
        ["maps.shape=[1,1,2]", "maps.density=0.6", "maps.carve=false", "maps.max_tries=1"],
    )
    with pytest.raises(MapError, match=r"cannot produce a solvable map \(seed 1000000\)"):
        held_out_maps(cfg, 3)


@pytest.mark.slow
def test_cli_evaluate_writes_json_and_figure(tiny_generalist: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from uavnav.cli import app

    out = tmp_path / "held_out.json"
    result = CliRunner().invoke(
        app,
        [
            "evaluate",
            str(tiny_generalist),
            "--set",
            "maps.density=0.1",
            "--count",
            "3",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert [p["label"] for p in data["policies"]][:3] == [
        "astar",
        "proposed",
        "proposed + visit memory",
    ]
    assert out.with_suffix(".png").is_file()
    manifest = json.loads((tiny_generalist / "manifest.json").read_text())
    assert manifest["kind"] == "generalist" and manifest["observation"]["kind"] == "patch"
    assert (tiny_generalist / "metrics.csv").read_text().startswith("variant,seed,episode")


def test_summarize_on_hand_worked_episodes() -> None:
    """Four episodes: two arrive (1.0 and 1.5 × A*), one collides, one times out."""
    from uavnav.jobs.held_out import summarize

    records = [
        {"outcome": "goal", "ratio": 1.0, "steps": 4, "rule_agreements": 4},
        {"outcome": "goal", "ratio": 1.5, "steps": 6, "rule_agreements": 3},
        {"outcome": "obstacle", "ratio": None, "steps": 2, "rule_agreements": 2},
        {"outcome": "timeout", "ratio": None, "steps": 10, "rule_agreements": 1},
    ]
    s = summarize(records)
    assert (s["episodes"], s["success_rate"], s["collision_rate"], s["timeout_rate"]) == (
        4,
        0.5,
        0.25,
        0.25,
    )
    ratio = s["ratio"]
    assert (ratio["mean"], ratio["median"], ratio["max"]) == (1.25, 1.25, 1.5)
    assert ratio["p90"] == pytest.approx(1.45)  # 1.0 + 0.9 × (1.5 − 1.0), linear
    assert ratio["optimal_fraction"] == 0.5
    assert ratio["histogram"]["counts"] == [1, 0, 0, 0, 1, 0]  # 1.0 in [1, 1.05), 1.5 in [1.5, 2)
    assert s["rule_agreement"] == 10 / 22  # agreeing moves over all moves
