"""Greedy rollouts with the per-episode visit memory, and the rule-only reference rollouts."""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.errors import ConfigError
from uavnav.jobs.held_out import evaluate_checkpoint
from uavnav.learn.bank import map_bank
from uavnav.learn.config import train_config
from uavnav.learn.networks import Dense, apply_mlp
from uavnav.learn.policy import load_policy
from uavnav.learn.rollout import greedy_rollouts, rule_rollouts
from uavnav.maps.generate import RandomMapConfig
from uavnav.maps.grid import MOVES, GridMap
from uavnav.maps.held_out import held_out_maps
from uavnav.mdp import core
from uavnav.mdp.observations import observe

# A 5×5×1 map: a wall across row 2 except column 4. From (1, 1) to the goal (4, 1) the rule
# (valid neighbour nearest the goal) goes to (1, 2) (√10, lower index than (1, 0)), then back to
# (1, 1) (3 < √13): it cycles until max_steps. With the visit memory it walks round the wall.
WALL = np.zeros((5, 5, 1), dtype=bool)
WALL[2, :4, 0] = True
TRAP = GridMap(WALL, start=(1, 1, 0), goal=(4, 1, 0))
AROUND = [(1, 1), (1, 2), (1, 3), (1, 4), (2, 4), (3, 4), (3, 3), (3, 2), (4, 2), (4, 1)]


def _zero_q(obs_size: int) -> tuple[Dense, ...]:
    """A network with Q ≡ 0, so the tie-break (δ ≥ 0) alone decides."""
    return (Dense(w=jnp.zeros((1, obs_size, 6)), b=jnp.zeros((1, 6))),)


def _config(variant: str = "proposed", max_steps: int = 30):
    return train_config(variant, overrides=["observation.kind=patch", f"mdp.max_steps={max_steps}"])


@pytest.mark.slow
def test_the_rule_cycles_in_the_trap_and_the_memory_walks_round_it() -> None:
    cfg = _config()
    bank = map_bank([TRAP])
    net = _zero_q(cfg.observation.size(TRAP.shape))
    plain = greedy_rollouts(net, bank, cfg)
    assert plain.outcome.tolist() == [[core.OUTCOME_TIMEOUT]] and plain.steps.tolist() == [[30]]
    assert plain.paths[0, 0, :5, :2].tolist() == [[1, 1], [1, 2], [1, 1], [1, 2], [1, 1]]
    memory = greedy_rollouts(net, bank, cfg, visit_memory=True)
    assert memory.outcome.tolist() == [[core.OUTCOME_GOAL]] and memory.steps.tolist() == [
        [9]
    ]  # = A* steps
    assert memory.paths[0, 0, :10, :2].tolist() == [list(c) for c in AROUND]
    assert memory.rule_agreements.tolist() == [[9]]  # Q ≡ 0: every move is the rule's
    for mem, want in ((False, plain), (True, memory)):
        rule = rule_rollouts(bank, cfg.mdp, visit_memory=mem)
        assert np.array_equal(rule.paths, want.paths)
        assert np.array_equal(rule.rule_agreements, rule.steps)


def test_memory_only_acts_where_the_tiebreak_does() -> None:
    cfg = _config("dqn-er")  # argmax learner: no tie-break, so no memory
    bank = map_bank([TRAP])
    net = _zero_q(cfg.observation.size(TRAP.shape))
    plain = greedy_rollouts(net, bank, cfg)
    memory = greedy_rollouts(net, bank, cfg, visit_memory=True)
    assert np.array_equal(plain.paths, memory.paths)
    # argmax of Q ≡ 0 is action 0 (+row), straight into the wall at (2, 1, 0).
    assert memory.outcome.tolist() == [[core.OUTCOME_OBSTACLE]] and memory.steps.tolist() == [[1]]
    assert memory.rule_agreements.tolist() == [[0]]  # the rule would have gone to (1, 2)


def _reference(
    q_of_cell: np.ndarray, grid: GridMap, mdp: core.MDPConfig, delta: float, memory: bool
) -> tuple[str, int, list[tuple[int, ...]], int]:
    """The docstring's rules as a plain loop: (outcome, steps, path, moves equal to the rule's)."""
    shape = np.array(grid.shape)
    goal = np.array(grid.goal)
    visits = np.zeros(grid.shape, dtype=int)
    pos = np.array(grid.start)
    visits[tuple(pos)] = 1
    path, agreements = [tuple(pos)], 0

    def valid(cell: np.ndarray) -> bool:
        return bool(np.all(cell >= 0) and np.all(cell < shape) and not grid.occupancy[tuple(cell)])

    def key(a: int) -> tuple:
        cell = pos + MOVES[a]
        seen = visits[tuple(cell)] if memory else 0
        return (seen, float(np.linalg.norm((cell - goal).astype(np.float32))), a)

    for step in range(1, mdp.max_steps + 1):
        q = q_of_cell[tuple(pos)]
        ok = [a for a in range(6) if valid(pos + MOVES[a])]
        near = [a for a in ok if q[a] >= q.max() - np.float32(delta)]
        action = min(near, key=key) if near else int(np.argmax(q))
        agreements += action == (min(ok, key=key) if ok else 0)
        target = pos + MOVES[action]
        inside = bool(np.all(target >= 0) and np.all(target < shape))
        if inside and grid.occupancy[tuple(target)]:
            if mdp.obstacle_terminates:
                path.append(tuple(pos))  # the rollout repeats the last cell
                return "obstacle", step, path, agreements
        elif inside:
            pos = target
        visits[tuple(pos)] += 1
        path.append(tuple(pos))
        if np.array_equal(pos, goal):
            return "goal", step, path, agreements
    return "timeout", mdp.max_steps, path, agreements


def _q_table(params: tuple[Dense, ...], grid: GridMap, cfg) -> np.ndarray:
    envp = core.env_params(grid)
    cells = jnp.asarray(np.argwhere(np.ones(grid.shape, dtype=bool)), dtype=jnp.int32)
    obs = jax.vmap(lambda c: observe(envp, c, cfg.observation))(cells)
    return np.asarray(apply_mlp(params, obs)).reshape(*grid.shape, 6)


@pytest.mark.slow
@pytest.mark.parametrize("delta", [0.0, None, float("inf")])
def test_vectorised_memory_rollout_matches_a_plain_loop(
    tiny_generalist: Path, delta: float | None
) -> None:
    policy = load_policy(tiny_generalist)
    cfg = policy.config
    grids = held_out_maps(RandomMapConfig(shape=(6, 6, 3), density=0.3), 6)
    d = cfg.learner.tiebreak_delta if delta is None else delta
    batch = greedy_rollouts(policy.params, map_bank(grids), cfg, visit_memory=True, delta=delta)
    for s in range(len(cfg.seeds)):
        params = tuple(Dense(layer.w[s], layer.b[s]) for layer in policy.params)
        for m, grid in enumerate(grids):
            outcome, steps, path, agree = _reference(
                _q_table(params, grid, cfg), grid, cfg.mdp, d, memory=True
            )
            assert core.OUTCOME_NAMES[batch.outcome[s, m]] == outcome
            assert batch.steps[s, m] == steps
            assert batch.paths[s, m, : steps + 1].tolist() == [list(c) for c in path]
            assert batch.rule_agreements[s, m] == agree


@pytest.fixture(scope="module")
def evaluation(tiny_generalist: Path) -> dict:
    return evaluate_checkpoint(tiny_generalist, None, 5, map_overrides=["maps.density=0.3"])


@pytest.mark.slow
def test_evaluation_rows_plain_memory_and_rule_only(evaluation: dict) -> None:
    result = evaluation
    rows = {p["label"]: p for p in result["policies"]}
    assert list(rows) == [
        "astar",
        "proposed",
        "proposed + visit memory",
        "proposed (δ 0, network alone)",
        "proposed (δ 0, network alone) + visit memory",
        "rule only",
        "rule only + visit memory",
    ]
    memory = [rows[k]["visit_memory"] for k in list(rows)[1:]]
    assert memory == [False, True, False, True, False, True]
    assert rows["proposed"]["tiebreak_delta"] == 20.0  # the run's own δ
    assert rows["proposed (δ 0, network alone)"]["tiebreak_delta"] == 0.0
    assert rows["rule only"]["tiebreak_delta"] is None  # ∞
    assert rows["rule only"]["decides"] == "rule" and rows["rule only"]["summary"]["episodes"] == 5
    assert rows["rule only"]["summary"]["rule_agreement"] == 1.0
    assert result["delta_overridden"] is False


@pytest.mark.slow
def test_delta_inf_makes_the_policy_the_rule(tiny_generalist: Path) -> None:
    """With δ = ∞ every valid action is near-optimal, so the network never decides."""
    result = evaluate_checkpoint(
        tiny_generalist, None, 5, delta=float("inf"), map_overrides=["maps.density=0.3"]
    )
    rows = {p["label"]: p for p in result["policies"]}
    assert "proposed (δ inf)" in rows and result["delta"] is None and result["delta_overridden"]
    for suffix in ("", " + visit memory"):
        mine, ref = rows["proposed (δ inf)" + suffix], rows["rule only" + suffix]
        assert mine["summary"]["rule_agreement"] == 1.0
        for s in mine["seeds"]:
            got = [(e["outcome"], e["steps"]) for e in mine["episodes"] if e["seed"] == s]
            assert got == [(e["outcome"], e["steps"]) for e in ref["episodes"]]


@pytest.mark.slow
def test_negative_delta_is_refused_before_work(tiny_generalist: Path) -> None:
    with pytest.raises(ConfigError, match=r"delta .* must be ≥ 0.*got -1"):
        evaluate_checkpoint(tiny_generalist, None, 2, delta=-1.0)


@pytest.mark.slow
def test_report_section_shows_every_row_and_who_decides(evaluation: dict, tmp_path: Path) -> None:
    from uavnav.jobs.held_out import write_evaluation
    from uavnav.report.report import held_out_section

    result = evaluation
    write_evaluation(result, tmp_path / "generalist.json")
    lines = held_out_section(tmp_path)
    for p in result["policies"]:
        row = f"| {p['label']} | {100 * p['summary']['success_rate']:.0f} |"
        assert any(line.startswith(row) for line in lines)
    memory = result["policies"][2]["summary"]
    p90 = memory["ratio"]["p90"] if memory["ratio"] else None
    want = f"| proposed + visit memory | 20 | yes | {'n/a' if p90 is None else f'{p90:.3f}'} | "
    assert any(line.startswith(want) for line in lines)
    assert any(line.startswith("| rule only + visit memory | ∞ | yes |") for line in lines)
    assert "![generalist](generalist.png)" in lines


@pytest.mark.slow
def test_a_policy_at_delta_0_is_shown_alone_and_with_the_papers_delta(tiny_planner: Path) -> None:
    """Who decides: at its own δ 0 only the network does; the paper's tie-break at one step's
    cost (δ 1) is the second pair of rows."""
    result = evaluate_checkpoint(tiny_planner, None, 4, map_overrides=["maps.density=0.3"])
    rows = {p["label"]: p for p in result["policies"]}
    assert list(rows) == [
        "astar",
        "proposed (δ 0, network alone)",
        "proposed (δ 0, network alone) + visit memory",
        "proposed (δ 1, tie-break)",
        "proposed (δ 1, tie-break) + visit memory",
        "rule only",
        "rule only + visit memory",
    ]
    assert rows["proposed (δ 0, network alone)"]["network"] == "planner"
    assert [rows[k]["tiebreak_delta"] for k in list(rows)[1:5]] == [0.0, 0.0, 1.0, 1.0]
