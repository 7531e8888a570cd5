"""The Q-network as the training loop sees it, whichever network it is.

The MLP reads an observation of the agent's cell (coords, one-hot or a patch of the map, through
Fourier features when they are on); the planner, a value-iteration network
(:mod:`uavnav.learn.planner`), ignores the observation and looks Q up in value maps it plans on
the whole map. The loop asks both the same questions (what is observed at a cell, Q of one
state, Q of a replayed batch, the weight penalty), so it never branches on the network itself
except to replan the value maps when the target network changes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax

from uavnav.learn.bank import MapBank, env_params
from uavnav.learn.config import LearnerConfig, TrainConfig
from uavnav.learn.networks import QParams, apply_mlp, fourier_features, init_mlp, weight_l2
from uavnav.learn.planner import (
    BELIEF_CHANNELS,
    CHANNELS,
    init_planner,
    mdp_params,
    plan_spec,
    planner_l2,
    q_lookup,
    value_maps,
)
from uavnav.mdp.core import MDPConfig
from uavnav.mdp.observations import observe, pad_occupancy, patch_features


def init_network(
    key: jax.Array,
    learner: LearnerConfig,
    input_size: int,
    sensing: bool = False,
    mdp: MDPConfig | None = None,
) -> QParams:
    """A fresh Q-network of ``learner``: the planner's zeros (with ``sensing``, the planner on a
    belief map, whose convolution has the unknown channel too), or the MLP's He-uniform layers
    for ``input_size`` inputs (:func:`uavnav.learn.memory.network_input_size`). The one place
    both training and the learner card (:mod:`uavnav.learn.card`, which counts its numbers)
    build it."""
    if learner.network == "planner":
        channels = BELIEF_CHANNELS if sensing else CHANNELS
        if learner.plan_init == "mdp":  # the MDP's rewards; unknown cells as free ones
            return mdp_params(mdp or MDPConfig(), learner.plan_kernel, channels)  # type: ignore[return-value]
        return init_planner(learner.plan_kernel, channels)  # type: ignore[return-value]
    return init_mlp(key, (input_size, *learner.hidden, 6))


class QFunction(NamedTuple):
    """What the loop asks of the Q-network of one config on one bank of maps."""

    planner: bool
    """Whether the network is the planner (else the MLP)."""
    observe: Callable[[jax.Array, jax.Array], jax.Array]
    """(map index, cell) → what the network reads there. Computed once per step and stored
    in the buffer, so updates never recompute it."""
    plan_values: Callable[[QParams], jax.Array]
    """params → the planner's value maps of every map of the bank (planner only)."""
    of_state: Callable[[QParams, jax.Array | None, jax.Array, jax.Array, jax.Array], jax.Array]
    """(params, value maps, map index, cell, observation) → Q (6,) of one state."""
    of_batch: Callable[
        [jax.Array | None, jax.Array, jax.Array], Callable[[QParams, jax.Array], jax.Array]
    ]
    """(value maps, map indices, cells) → ``q_fn(params, obs)`` (B, 6) of a replayed batch,
    for the loss and the TD targets."""
    l2: Callable[[QParams], jax.Array]
    """The weight penalty the loss adds (λ times it)."""


def q_function(config: TrainConfig, bank: MapBank) -> QFunction:
    """The loop's view of ``config``'s Q-network on ``bank``."""
    lcfg, mcfg, ocfg = config.learner, config.mdp, config.observation
    grid_shape = tuple(int(s) for s in bank.occupancy.shape[1:])
    octaves = lcfg.input_octaves

    if ocfg.kind == "patch":
        padded = pad_occupancy(bank.occupancy, ocfg.patch_radius)

        def obs_of(m: jax.Array, position: jax.Array) -> jax.Array:
            goal = bank.goal[m]
            obs = patch_features(padded, m, position, goal, grid_shape, ocfg.patch_radius)
            return fourier_features(obs, octaves)

    else:

        def obs_of(m: jax.Array, position: jax.Array) -> jax.Array:
            return fourier_features(observe(env_params(bank, m), position, ocfg), octaves)

    planner = lcfg.network == "planner"
    spec = plan_spec(lcfg, mcfg)
    if planner and config.sensor.kind != "none":
        return _belief_planner(spec)

    def plan_values(params: QParams) -> jax.Array:
        return value_maps(params, bank.occupancy, bank.goal, spec)  # type: ignore[arg-type]

    def q_of(
        params: QParams, values: jax.Array | None, m: jax.Array, position: jax.Array, obs: jax.Array
    ) -> jax.Array:
        if not planner:
            return apply_mlp(params, obs)
        grid = bank.occupancy[m]
        return q_lookup(params, grid, bank.goal[m], values[m], position, spec)  # type: ignore[arg-type,index]

    def q_batch(
        values: jax.Array | None, maps: jax.Array, positions: jax.Array
    ) -> Callable[[QParams, jax.Array], jax.Array]:
        if not planner:
            return apply_mlp
        return lambda p, obs: jax.vmap(lambda m, s, o: q_of(p, values, m, s, o))(
            maps, positions, obs
        )

    return QFunction(
        planner=planner,
        observe=obs_of,
        plan_values=plan_values,
        of_state=q_of,
        of_batch=q_batch,
        l2=planner_l2 if planner else weight_l2,
    )


def _belief_planner(spec: object) -> QFunction:
    """The planner on a belief map (:mod:`uavnav.learn.belief_planner`): what it reads is
    planned by the world at every step (``observe`` is the world's), so its Q-values come from
    the stored inputs alone, like the MLP's from its observation; no value maps are kept."""
    from uavnav.learn.belief_planner import q_from_inputs

    def q_of(
        params: QParams, values: jax.Array | None, m: jax.Array, position: jax.Array, obs: jax.Array
    ) -> jax.Array:
        return q_from_inputs(params, obs, spec)  # type: ignore[arg-type]

    def q_batch(
        values: jax.Array | None, maps: jax.Array, positions: jax.Array
    ) -> Callable[[QParams, jax.Array], jax.Array]:
        return lambda p, obs: jax.vmap(lambda o: q_from_inputs(p, o, spec))(obs)  # type: ignore[arg-type]

    def unplanned(m: jax.Array, position: jax.Array) -> jax.Array:
        raise NotImplementedError("the planner on a belief reads what the world plans")

    return QFunction(
        planner=False,  # no value maps to replan at target copies
        observe=unplanned,
        plan_values=lambda params: None,  # type: ignore[arg-type,return-value]
        of_state=q_of,
        of_batch=q_batch,
        l2=planner_l2,  # type: ignore[arg-type]
    )
