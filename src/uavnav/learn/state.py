"""What a training run carries from step to step: the state a checkpoint saves, and what each
phase of a loop iteration hands to the next (see :mod:`uavnav.learn.train`). The per-episode
metrics it carries are :mod:`uavnav.learn.episode_metrics`."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax

from uavnav.learn import replay as rb
from uavnav.learn.episode_metrics import EpisodeMetrics, EpisodeTotals
from uavnav.learn.networks import QParams
from uavnav.mdp import core


class TrainState(NamedTuple):
    """Everything a seed's run carries from step to step (and what a checkpoint saves)."""

    params: QParams
    target_params: QParams
    opt_state: optax.OptState
    replay: rb.ReplayState | None
    visits: jax.Array | None
    """int32 (M, R, C, A) visits of every cell over the run (count bonus only, else None)."""
    env: core.EnvState
    map_index: jax.Array
    key: jax.Array
    total_steps: jax.Array
    updates: jax.Array
    episode: jax.Array
    totals: EpisodeTotals
    metrics: EpisodeMetrics
    average_params: QParams | None = None
    """Exponential moving average of ``params`` (``average_policy`` on, else None): the weights
    the greedy policy is judged on (see :func:`policy_params`)."""
    value_maps: jax.Array | None = None
    """float32 (M, R, C, A): the planner's value of every cell of every map under the target
    parameters, recomputed at each target copy (``network = "planner"`` only, else None)."""


def policy_params(state: TrainState) -> QParams:
    """The weights a trained seed's greedy policy uses: the running average when the learner
    keeps one, else the online network's."""
    return state.params if state.average_params is None else state.average_params


def tree_where(cond: jax.Array, new: object, old: object) -> object:
    """``new`` where ``cond``, else ``old``, leaf by leaf: how a step's writes are masked for a
    seed that is frozen or does not update."""
    return jax.tree.map(lambda a, b: jnp.where(cond, a, b), new, old)


class Acted(NamedTuple):
    """What a seed's acting phase (:func:`uavnav.learn.act.act`) hands to the others."""

    key: jax.Array
    u: jax.Array
    """Uniforms of this step, named in :mod:`uavnav.learn.act` (exploration, random action,
    next map, exploring start), then the replay draws."""
    q: jax.Array
    eps: jax.Array
    obs: jax.Array
    """What the network read before the step."""
    position: jax.Array
    """The cell the learner believed it was in before the step."""
    action: jax.Array
    res: core.StepResult


class Stored(NamedTuple):
    """What a seed's storing phase (:func:`uavnav.learn.store.store`) changes."""

    item: rb.Transition
    """This step's transition, its reward the one the learner learns from."""
    replay: rb.ReplayState | None
    """The buffer with this step's transition inserted."""
    visits: jax.Array | None
    """The visit counts with this step's next cell counted (count bonus only)."""


class Learned(NamedTuple):
    """What a seed's learning phase (:mod:`uavnav.learn.update`) changes."""

    params: QParams
    target_params: QParams
    opt_state: optax.OptState
    replay: rb.ReplayState | None
    updates: jax.Array
    td_loss: jax.Array
    updated: jax.Array
    """Whether this step updated the network."""
    value_maps: jax.Array | None = None
