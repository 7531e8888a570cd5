"""core.reset/step against the plain-Python reference, and under vmap over maps."""

from __future__ import annotations

import itertools
from collections import Counter

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.errors import ConfigError
from uavnav.maps.grid import GridMap
from uavnav.mdp import core

from .reference_mdp import ReferenceGridWorld, goal_seeking_actions, random_grid

OUTCOME_CODES = {
    "none": core.OUTCOME_NONE,
    "goal": core.OUTCOME_GOAL,
    "obstacle": core.OUTCOME_OBSTACLE,
    "off_grid": core.OUTCOME_OFF_GRID,
}

jit_step = jax.jit(core.step, static_argnums=3)


@pytest.mark.parametrize(
    ("out_of_grid", "obstacle_terminates"),
    list(itertools.product(["stay", "obstacle"], [True, False])),
)
def test_core_step_matches_reference(out_of_grid: str, obstacle_terminates: bool) -> None:
    cfg = core.MDPConfig(
        out_of_grid=out_of_grid,  # type: ignore[arg-type]
        obstacle_terminates=obstacle_terminates,
        max_steps=10,
        goal_reward=100.0,
        obstacle_reward=-100.0,
        step_reward=-1.0,
    )
    rng = np.random.default_rng(7)
    seen: Counter[str] = Counter()
    # Dense small maps hit obstacles and walls; a sparse large one lets episodes truncate.
    for shape, density in [((5, 4, 3), 0.3)] * 4 + [((8, 8, 6), 0.02)] * 2:
        grid = random_grid(rng, shape=shape, density=density)
        world = ReferenceGridWorld(
            grid, obstacle_terminates=obstacle_terminates, out_of_grid=out_of_grid, max_steps=10
        )
        params = core.env_params(grid)
        state = core.reset(params)
        assert tuple(np.asarray(state.position)) == world.reset()
        for i, action in enumerate(goal_seeking_actions(rng, world, 80)):
            expected = world.step(action)
            got = jit_step(params, state, jnp.int32(action), cfg)
            where = f"map {grid.start}→{grid.goal}, step {i}, action {action}"
            assert tuple(np.asarray(got.state.position)) == expected.position, where
            assert float(got.reward) == expected.reward, where
            assert bool(got.terminated) == expected.terminated, where
            assert bool(got.truncated) == expected.truncated, where
            assert int(got.outcome) == OUTCOME_CODES[expected.outcome], where
            assert int(got.state.time) == world.time, where
            seen[expected.outcome] += 1
            seen["truncated"] += expected.truncated
            state = got.state
            if expected.terminated or expected.truncated:
                world.reset()
                state = core.reset(params)
    # The sequences exercised every rule of this setting, so agreement means something.
    assert seen["goal"] > 0 and seen["obstacle"] > 0 and seen["none"] > 0 and seen["truncated"] > 0
    if out_of_grid == "stay":
        assert seen["off_grid"] > 0


def test_custom_rewards_reach_the_step() -> None:
    """Reward values come from the config, not constants baked into the step."""
    rng = np.random.default_rng(3)
    cfg = core.MDPConfig(goal_reward=7.5, obstacle_reward=-3.0, step_reward=-0.25, max_steps=9)
    grid = random_grid(rng)
    world = ReferenceGridWorld(
        grid, goal_reward=7.5, obstacle_reward=-3.0, step_reward=-0.25, max_steps=9
    )
    params = core.env_params(grid)
    state = core.reset(params)
    rewards = set()
    for action in goal_seeking_actions(rng, world, 60):
        expected = world.step(action)
        got = jit_step(params, state, jnp.int32(action), cfg)
        assert float(got.reward) == expected.reward
        rewards.add(expected.reward)
        state = got.state
        if expected.terminated or expected.truncated:
            world.reset()
            state = core.reset(params)
    assert rewards <= {7.5, -3.0, -0.25} and -0.25 in rewards


def test_vmap_over_maps_equals_per_map_calls() -> None:
    rng = np.random.default_rng(11)
    grids = [random_grid(rng, shape=(4, 5, 3)) for _ in range(5)]
    cfg = core.MDPConfig(max_steps=6)
    bank = jax.tree.map(lambda *xs: jnp.stack(xs), *[core.env_params(g) for g in grids])
    starts = jax.vmap(core.reset)(bank)
    np.testing.assert_array_equal(np.asarray(starts.position), [g.start for g in grids])

    batched = jax.jit(jax.vmap(core.step, in_axes=(0, 0, 0, None)), static_argnums=3)
    for _ in range(20):
        # Random free cells and clocks, so every rule can fire in one batched call.
        positions = np.array(
            [np.argwhere(~g.occupancy)[rng.integers(int(g.n_free))] for g in grids], np.int32
        )
        times = rng.integers(0, 6, size=len(grids)).astype(np.int32)
        actions = rng.integers(0, 6, size=len(grids)).astype(np.int32)
        states = core.EnvState(jnp.asarray(positions), jnp.asarray(times))
        together = batched(bank, states, jnp.asarray(actions), cfg)
        for m, grid in enumerate(grids):
            one = jit_step(
                core.env_params(grid),
                core.EnvState(jnp.asarray(positions[m]), jnp.int32(times[m])),
                jnp.int32(actions[m]),
                cfg,
            )
            mine = jax.tree.map(lambda x, m=m: x[m], together)
            for path, a, b in zip(
                jax.tree_util.tree_flatten_with_path(one)[0],
                jax.tree.leaves(one),
                jax.tree.leaves(mine),
                strict=True,
            ):
                np.testing.assert_array_equal(a, b, err_msg=f"map {m} {path[0]}")


def test_truncation_is_not_termination() -> None:
    """At max_steps the episode truncates; reaching the goal on that very step terminates."""
    grid = GridMap(np.zeros((5, 4, 3), dtype=bool), start=(0, 0, 0), goal=(2, 2, 1))
    params = core.env_params(grid)
    cfg = core.MDPConfig(max_steps=3)
    state = core.EnvState(jnp.asarray([1, 2, 1], jnp.int32), jnp.int32(2))  # third step next
    into_goal = jit_step(params, state, jnp.int32(0), cfg)  # +row enters (2, 2, 1)
    assert bool(into_goal.terminated) and not bool(into_goal.truncated)
    assert float(into_goal.reward) == 100.0
    away = jit_step(params, state, jnp.int32(1), cfg)  # −row goes to (0, 2, 1)
    assert bool(away.truncated) and not bool(away.terminated)
    assert float(away.reward) == -1.0
    early = jit_step(params, state._replace(time=jnp.int32(1)), jnp.int32(1), cfg)
    assert not bool(early.truncated) and not bool(early.terminated)


@pytest.mark.parametrize(
    ("field", "value"),
    [("max_steps", 0), ("max_steps", -3), ("out_of_grid", "wrap"), ("goal_reward", np.inf)],
)
def test_bad_mdp_config_raises(field: str, value: object) -> None:
    with pytest.raises(ConfigError, match=f"mdp.{field}"):
        core.MDPConfig(**{field: value})  # type: ignore[arg-type]


def test_outcome_names_are_indexed_by_their_codes() -> None:
    """One table for steps and episodes: every code, the timeout included, names itself."""
    codes = {**OUTCOME_CODES, "timeout": core.OUTCOME_TIMEOUT}
    assert sorted(codes.values()) == list(range(len(core.OUTCOME_NAMES)))
    for name, code in codes.items():
        assert core.OUTCOME_NAMES[code] == name
