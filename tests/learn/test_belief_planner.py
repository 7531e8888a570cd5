"""The planner on a belief map: the same plan as the known-map planner where everything is seen,
one Q-value from the stored inputs as from a whole plan, nothing of the true map beyond what the
sensor saw, and a learner that learns a tunnel through a lidar."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.jobs.train_run import evaluate_seeds
from uavnav.learn.bank import map_bank
from uavnav.learn.belief_planner import belief_q, input_size, plan_inputs, q_from_inputs
from uavnav.learn.card import learner_card
from uavnav.learn.config import train_config
from uavnav.learn.initial_state import seed_keys
from uavnav.learn.planner import (
    BELIEF_CHANNELS,
    PlannerParams,
    PlanSpec,
    mdp_params,
    q_map,
)
from uavnav.learn.sensing import learner_world
from uavnav.learn.train import make_train
from uavnav.maps.grid import GridMap
from uavnav.mdp.core import MDPConfig, env_params

SENSE = ["sensor.kind=lidar", "observation.kind=belief_patch"]
SPEC = PlanSpec(gamma=0.95, iterations=40, stays=True, unit=100.0)


def _with_unknown(params: PlannerParams, weights: tuple[float, float]) -> PlannerParams:
    """``params`` (three channels) with a fourth, the unknown cell's, of ``weights``."""
    k = params.kernel.shape[0]
    extra = (
        jnp.zeros((k, k, k, 1, 2), jnp.float32)
        .at[k // 2, k // 2, k // 2, 0]
        .set(jnp.asarray(weights))
    )
    return params._replace(kernel=jnp.concatenate([params.kernel, extra], axis=3))


def _maze(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    occ = rng.random((7, 6, 4)) < 0.25
    occ[0, 0, 0] = occ[6, 5, 3] = False
    return occ


@pytest.mark.parametrize("seed", [0, 1])
def test_a_belief_that_has_seen_everything_plans_as_the_known_map(seed: int) -> None:
    occ = jnp.asarray(_maze(seed))
    goal = jnp.array([6, 5, 3])
    known_map = mdp_params(MDPConfig())
    belief = _with_unknown(known_map, (-0.5, 0.3))  # never read: every cell is known
    q_true = q_map(known_map, occ, goal, SPEC)
    seen = jnp.ones(occ.shape, bool)
    for cell in np.argwhere(~np.asarray(occ))[:12]:
        got = belief_q(belief, occ, seen, goal, jnp.asarray(cell), SPEC)
        np.testing.assert_allclose(got, q_true[tuple(cell)], rtol=1e-5, atol=1e-3)


def test_the_stored_inputs_give_the_whole_plan_s_q() -> None:
    """Two implementations: Q read from a whole-map plan on the belief, and Q from the inputs a
    step stores (six patches of a 3³ kernel, V̄ there and here, the on-grid flags)."""
    rng = np.random.default_rng(3)
    params = PlannerParams(
        jnp.asarray(rng.normal(0, 0.2, (3, 3, 3, BELIEF_CHANNELS, 2)), jnp.float32),
        jnp.asarray([-0.01, 0.2], jnp.float32),
        jnp.float32(-0.02),
    )
    blocked = jnp.asarray(_maze(4))
    known = jnp.asarray(rng.random(blocked.shape) < 0.6)
    goal = jnp.array([6, 5, 3])
    whole = q_map(params, blocked, goal, SPEC, ~known)
    for cell in ([0, 0, 0], [3, 2, 1], [6, 5, 2], [6, 0, 3]):
        inputs = plan_inputs(params, blocked, known, goal, jnp.asarray(cell), SPEC)
        assert inputs.shape == (input_size(3),)
        np.testing.assert_allclose(
            q_from_inputs(params, inputs, SPEC), whole[tuple(cell)], rtol=1e-5, atol=1e-4
        )


def test_what_the_planner_reads_holds_nothing_the_sensor_did_not_see() -> None:
    """Two true maps that differ only in cells the first scan cannot see give the same inputs."""
    occ = np.zeros((8, 6, 5), bool)
    occ[4, :, :] = True  # a wall across the rows: what lies behind it is never scanned
    occ[4, 2, 2] = False
    other = occ.copy()
    other[6:, :, :3] = True  # behind the wall
    cfg = train_config("proposed-plus", overrides=SENSE)
    worlds = []
    for grid_occ in (occ, other):
        grid = GridMap(grid_occ, start=(1, 2, 2), goal=(7, 2, 4))
        bank = map_bank(grid)
        world = learner_world(cfg, bank, None)  # type: ignore[arg-type]
        state = world.reset(env_params(grid), jax.random.PRNGKey(0))
        params = _with_unknown(mdp_params(cfg.mdp), (-0.3, 0.0))
        worlds.append(np.asarray(world.observe(jnp.int32(0), state, params)))
    np.testing.assert_array_equal(worlds[0], worlds[1])


def test_the_card_counts_the_unknown_channel() -> None:
    card = learner_card(train_config("proposed-plus", overrides=SENSE), (20, 20, 10))
    assert card.learned_parameters == 4 * 2 + 2 + 1  # the 1³ kernel of four channels, bias, stay
    assert any("belief map" in item for item in card.built_in)


@pytest.mark.slow
def test_proposed_plus_with_a_lidar_learns_a_tunnel() -> None:
    occ = np.ones((7, 3, 3), bool)
    occ[:, 1, 1] = False  # a straight tunnel, 7 cells long
    grid = GridMap(occ, start=(0, 1, 1), goal=(6, 1, 1), name="corridor")
    cfg = train_config(
        "proposed-plus", overrides=[*SENSE, "mdp.max_steps=30"], episodes=200, seeds=(0, 1)
    )
    state = make_train(cfg, map_bank(grid), grid.cell_size).train(seed_keys(cfg.seeds))
    evaluation = evaluate_seeds(cfg, state, grid)
    for seed in evaluation.seeds:
        assert seed.success and seed.steps == 6, seed


def test_a_planner_started_at_the_mdp_s_rewards_flies_a_tunnel_before_any_update() -> None:
    """``plan_init=mdp``: the untrained planner plans with the MDP's rewards, unknown cells as
    free ones (D* Lite's assumption), so it flies the tunnel at once (from zeros every Q-value is
    0 and only the tie-break moves it)."""
    occ = np.ones((7, 3, 3), bool)
    occ[:, 1, 1] = False
    grid = GridMap(occ, start=(0, 1, 1), goal=(6, 1, 1), name="corridor")
    steps = {}
    for init in ("mdp", "zeros"):
        cfg = train_config(
            "proposed-plus",
            overrides=[*SENSE, "mdp.max_steps=20", f"learner.plan_init={init}"],
            seeds=(0,),
        )
        state = make_train(cfg, map_bank(grid), grid.cell_size).init(seed_keys(cfg.seeds))
        seed = evaluate_seeds(cfg, state, grid).seeds[0]
        steps[init] = seed.steps if seed.success else None
        card = learner_card(cfg, grid.shape)
        assert any("MDP's own rewards" in b for b in card.built_in) == (init == "mdp")
    assert steps["mdp"] == 6


def test_next_move_plans_beyond_as_free_and_reads_the_unknown_it_enters() -> None:
    """``plan_unknown=next_move``: V̄ is the plan with every unknown cell free (as if all were
    known), and only the six entered cells carry their unknown flag."""
    rng = np.random.default_rng(5)
    params = PlannerParams(
        jnp.asarray(rng.normal(0, 0.2, (1, 1, 1, BELIEF_CHANNELS, 2)), jnp.float32),
        jnp.asarray([-0.01, 0.2], jnp.float32),
        jnp.float32(-0.02),
    )
    blocked = jnp.asarray(_maze(6))
    known = jnp.asarray(rng.random(blocked.shape) < 0.5)
    goal, cell = jnp.array([6, 5, 3]), jnp.array([3, 2, 1])
    nxt = plan_inputs(params, blocked, known, goal, cell, SPEC, unknown_beyond=False)
    seen = plan_inputs(params, blocked, jnp.ones_like(known), goal, cell, SPEC)
    n = 6 * BELIEF_CHANNELS
    np.testing.assert_allclose(nxt[n:], seen[n:], rtol=1e-6)  # V̄ there and here, on-grid flags
    flags = np.asarray(nxt[:n]).reshape(6, BELIEF_CHANNELS)[:, 3]
    target = np.asarray(cell)[None] + np.array(
        [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    )
    expected = [float(not np.asarray(known)[tuple(t)]) for t in target]
    assert flags.tolist() == expected
