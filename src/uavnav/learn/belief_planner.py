"""The value-iteration network on a belief map: proposed-plus's planner where the map is unknown.

With a sensor the planner (:mod:`uavnav.learn.planner`) plans on what the drone believes instead
of the true map: its convolution reads four channels — believed occupied, goal, outside the grid
and **unknown** (never seen) — so it learns, by the same DQN updates, what entering a cell it
has not seen pays and whether an episode goes on there, and how far to trust a cell the belief
calls occupied. Nothing tells it that unknown cells are free (D* Lite's assumption) or blocked;
the TD targets do, from the collisions and arrivals it meets.

The belief changes at every step, so the value map cannot be kept between target copies as on
the known map. Instead each step plans once on the belief of the state it is in, under the
*target* parameters, and stores what a Q-value needs (:func:`plan_inputs`): the convolution's
inputs around the six cells the moves lead to, the planned values V̄ there and here, and which
moves stay on the grid. A Q-value is then ``r_θ(s′) + γ·κ_θ(s′)·V̄(s′)`` from those numbers alone
(:func:`q_from_inputs`), with the gradient reaching θ through the cell entered (the one-step
gradient of fixed-point models, as on the known map). V̄ is the one planned when the step was
taken: a replayed transition keeps the value map of the target parameters of its time.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavnav.learn.planner import (
    BELIEF_CHANNELS,
    PlannerParams,
    PlanSpec,
    kernel_offsets,
    kernel_terms,
    off_grid_q,
    value_iteration,
)
from uavnav.mdp.core import MOVES_JAX, in_grid


def input_size(kernel: int) -> int:
    """Numbers :func:`plan_inputs` gives: the six k³ × 4 input patches, V̄ at the six cells the
    moves lead to, V̄ here, and the six on-grid flags."""
    return 6 * kernel**3 * BELIEF_CHANNELS + 6 + 1 + 6


def plan_inputs(
    params: PlannerParams,
    blocked: jax.Array,
    known: jax.Array,
    goal: jax.Array,
    position: jax.Array,
    spec: PlanSpec,
    unknown_beyond: bool = True,
) -> jax.Array:
    """What a Q-value at ``position`` needs, as one flat vector (:func:`input_size`): plans V on
    the belief (``blocked``: believed occupied, ``known``: ever seen) under ``params``. Without
    ``unknown_beyond`` the plan takes unknown cells as free, and only the cells the six moves
    enter now carry the unknown channel (``learner.plan_unknown = "next_move"``)."""
    kernel = params.kernel.shape[0]
    unknown = ~known
    planned = unknown if unknown_beyond else jnp.zeros_like(unknown)
    value = value_iteration(params, blocked, goal, spec, planned)
    target = position[None, :] + MOVES_JAX
    inside, t = in_grid(target, blocked.shape)
    cells = target[:, None, :] + kernel_offsets(kernel)[None, :, :]  # (6, k³, 3)
    cells_inside, c = in_grid(cells, blocked.shape)
    out = ~cells_inside
    occupied = blocked[c[..., 0], c[..., 1], c[..., 2]] & cells_inside
    is_goal = jnp.all(cells == goal, axis=-1) & cells_inside
    unseen = unknown[c[..., 0], c[..., 1], c[..., 2]] & cells_inside
    features = jnp.stack([occupied, is_goal, out, unseen], axis=-1).astype(jnp.float32)
    v_next = value[t[:, 0], t[:, 1], t[:, 2]]
    here = value[position[0], position[1], position[2]]
    return jnp.concatenate([features.reshape(-1), v_next, here[None], inside.astype(jnp.float32)])


def q_from_inputs(params: PlannerParams, inputs: jax.Array, spec: PlanSpec) -> jax.Array:
    """Q (6,) from :func:`plan_inputs`' vector: ``r(s′) + γ·κ(s′)·V̄(s′)`` on the grid, the
    off-grid term otherwise."""
    kernel = params.kernel.shape[0]
    n = 6 * kernel**3 * BELIEF_CHANNELS
    features = inputs[:n].reshape(6, kernel**3, BELIEF_CHANNELS)
    v_next, here, inside = inputs[n : n + 6], inputs[n + 6], inputs[n + 7 : n + 13] > 0.5
    weights = params.kernel.reshape(-1, BELIEF_CHANNELS, 2)  # offsets in kernel_offsets' order
    reward, carry = kernel_terms(params, jnp.einsum("nof,ofk->nk", features, weights), spec)
    return jnp.where(inside, reward + spec.gamma * carry * v_next, off_grid_q(params, here, spec))


def belief_q(
    params: PlannerParams,
    blocked: jax.Array,
    known: jax.Array,
    goal: jax.Array,
    position: jax.Array,
    spec: PlanSpec,
    unknown_beyond: bool = True,
) -> jax.Array:
    """Q (6,) at ``position`` planned on the belief with ``params`` alone (greedy roll-outs
    and the navigator: the target and the online parameters are the same)."""
    inputs = plan_inputs(params, blocked, known, goal, position, spec, unknown_beyond)
    return q_from_inputs(params, inputs, spec)
