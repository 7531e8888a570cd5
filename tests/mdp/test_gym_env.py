"""The Gymnasium wrapper: checker, equivalence with the JAX core, vector env, config errors."""

from __future__ import annotations

import warnings

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uavnav  # noqa: F401  (registers uavnav/Grid3D-v0)
from uavnav.errors import ConfigError
from uavnav.mdp import core
from uavnav.mdp.observations import ObservationConfig, observe

from .reference_mdp import ReferenceGridWorld, goal_seeking_actions, random_grid

ENV_ID = "uavnav/Grid3D-v0"


@pytest.mark.parametrize("kind", ["coords", "onehot", "patch"])
def test_check_env_passes_on_the_paper_map(kind: str) -> None:
    env = gym.make(ENV_ID, map="paper", observation={"kind": kind})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a checker warning is a failure too
        check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (ObservationConfig(kind).size((10, 10, 10)),)
    env.close()


def test_gym_env_and_core_give_identical_trajectories() -> None:
    rng = np.random.default_rng(21)
    grid = random_grid(rng, shape=(5, 4, 3), density=0.2)
    mdp = core.MDPConfig(max_steps=9)
    obs_cfg = ObservationConfig(kind="patch", patch_radius=1)
    env = gym.make(ENV_ID, map=grid, mdp={"max_steps": 9}, observation=obs_cfg).unwrapped
    params = core.env_params(grid)
    step = jax.jit(lambda s, a: core.step(params, s, a, mdp))
    obs, info = env.reset(seed=0)
    state = core.reset(params)
    actions = goal_seeking_actions(rng, ReferenceGridWorld(grid, max_steps=9), 70)
    ends = 0
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        result = step(state, jnp.int32(action))
        np.testing.assert_array_equal(info["position"], np.asarray(result.state.position))
        np.testing.assert_array_equal(
            obs, np.asarray(observe(params, result.state.position, obs_cfg))
        )
        assert reward == float(result.reward)
        assert (terminated, truncated) == (bool(result.terminated), bool(result.truncated))
        state = result.state
        if terminated or truncated:
            ends += 1
            obs, info = env.reset()
            state = core.reset(params)
            np.testing.assert_array_equal(info["position"], grid.start)
    assert ends >= 3


def test_sync_vector_env_runs_like_single_envs() -> None:
    rng = np.random.default_rng(4)
    grid = random_grid(rng, shape=(5, 4, 3), density=0.2)
    n = 2
    vec = gym.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="sync", map=grid, mdp={"max_steps": 6}
    )
    singles = [gym.make(ENV_ID, map=grid, mdp={"max_steps": 6}).unwrapped for _ in range(n)]
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (n, 3) and obs.dtype == np.float32
    for env in singles:
        env.reset(seed=0)
    alive = np.ones(n, dtype=bool)  # compare each copy until its first episode ends
    for _ in range(12):
        actions = rng.integers(0, 6, size=n)
        obs, rewards, terminated, truncated, _ = vec.step(actions)
        assert obs.shape == (n, 3) and rewards.shape == (n,)
        for i, env in enumerate(singles):
            if alive[i]:
                o, r, te, tr, _ = env.step(int(actions[i]))
                np.testing.assert_array_equal(obs[i], o)
                assert (rewards[i], terminated[i], truncated[i]) == (r, te, tr)
                alive[i] = not (te or tr)
    assert not alive.any(), "max_steps=6 must end every first episode within 12 steps"
    vec.close()


def test_gym_env_rejects_bad_config_and_actions() -> None:
    with pytest.raises(ConfigError, match="max_steps"):
        gym.make(ENV_ID, map="paper", mdp={"max_steps": 0})
    with pytest.raises(ConfigError, match="kind must be one of"):
        gym.make(ENV_ID, map="paper", observation={"kind": "image"})
    with pytest.raises(ConfigError, match="unknown config key"):
        gym.make(ENV_ID, map="paper", mdp={"max_step": 10})
    env = gym.make(ENV_ID, map="paper").unwrapped
    env.reset()
    with pytest.raises(ValueError, match=r"0\.\.5"):
        env.step(6)
