"""What a training run carries from step to step: the state a checkpoint saves, and what each
phase of a loop iteration hands to the next (see :mod:`uavnav.learn.train`). The per-episode
metrics it carries are :mod:`uavnav.learn.episode_metrics`."""

from __future__ import annotations

from typing import NamedTuple

import jax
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


class Acted(NamedTuple):
    """What a seed's acting phase hands to learning and bookkeeping."""

    key: jax.Array
    u: jax.Array
    """Uniforms of this step: exploration, random action, next map, replay draws."""
    q: jax.Array
    eps: jax.Array
    res: core.StepResult
    item: rb.Transition
    replay: rb.ReplayState | None
    """The buffer with this step's transition inserted."""
    visits: jax.Array | None
    """The visit counts with this step's next cell counted (count bonus only)."""
    do_update: jax.Array


class Learned(NamedTuple):
    """What a seed's learning phase changes."""

    params: QParams
    target_params: QParams
    opt_state: optax.OptState
    replay: rb.ReplayState | None
    updates: jax.Array
    td_loss: jax.Array
    value_maps: jax.Array | None = None
