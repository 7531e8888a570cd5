"""Replay buffers as pure functions over a state pytree (uniform and proportional prioritized).

The buffer holds no state of its own: ``init`` builds a :class:`ReplayState`, ``insert`` and
``update_priorities`` return a new one, ``sample_*`` read it. All of it runs inside ``jit``.

Prioritized replay (Schaul et al. 2016, proportional variant): transition i has priority
``p_i = (|δ_i| + ε)^α`` and is drawn with probability ``P(i) = p_i / Σ p``; importance weights
``w_i = (N·P(i))^(−β)`` are normalised by their maximum over the batch; new transitions enter at
the largest priority seen so far.

Instead of a binary sum-tree (log₂ N dependent gathers and scatters, slow inside XLA), the
priorities sit in a three-level tree of wide nodes: blocks of ``block`` slots, groups of
``block`` blocks, with exact sums per block and per group (``block`` ≈ ∛N, so each level holds
about ∛N children). A draw descends group → block → slot, each step a prefix sum over ∛N values
written as one masked sum (XLA:CPU's cumulative sums are several times slower at these sizes).
Sums are recomputed from the children on every change, so there is no floating-point drift.
Sampling is stratified: the j-th draw of a batch of B falls in the j-th of B equal slices of the
total priority mass.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from uavnav.learn.fixed_order import pairwise_sum, prefix_sum


class Transition(NamedTuple):
    """One step of experience; the buffer holds each field with a leading slot axis."""

    obs: jax.Array
    """float32 (d,) observation before the step."""
    position: jax.Array
    """int32 (3,) cell before the step (the tie-break needs it)."""
    action: jax.Array
    """int32 ()."""
    reward: jax.Array
    """float32 () learning reward (shaped when shaping is on)."""
    next_obs: jax.Array
    """float32 (d,)."""
    next_position: jax.Array
    """int32 (3,)."""
    done: jax.Array
    """bool () terminated (not truncated): no bootstrap."""
    goal: jax.Array
    """bool () the step reached the goal (for high-reward emphasis)."""
    map_index: jax.Array
    """int32 () which map of the bank the step happened on."""
    next_valid: jax.Array
    """bool (6,) which actions from ``next_position`` stay on the grid and out of obstacles."""
    next_distance: jax.Array
    """float32 (6,) distance to the goal of each action's cell from ``next_position``; with
    ``next_valid`` all the tie-break needs, stored so TD targets need no map look-ups."""


#: Shape and dtype of each Transition field; "obs" stands for the observation's length d.
_FIELDS: tuple[tuple[str, tuple[int | str, ...], jnp.dtype], ...] = (
    ("obs", ("obs",), jnp.float32),
    ("position", (3,), jnp.int32),
    ("action", (), jnp.int32),
    ("reward", (), jnp.float32),
    ("next_obs", ("obs",), jnp.float32),
    ("next_position", (3,), jnp.int32),
    ("done", (), jnp.bool_),
    ("goal", (), jnp.bool_),
    ("map_index", (), jnp.int32),
    ("next_valid", (6,), jnp.bool_),
    ("next_distance", (6,), jnp.float32),
)
_FIXED_WIDTH = sum(math.prod(shape) for _, shape, _ in _FIELDS if "obs" not in shape)


def pack(item: Transition) -> jax.Array:
    """One transition as a float32 row (..., D): every field is exact in float32 (observations
    are float32 already; cells, actions and map indices are small integers; flags are 0/1)."""
    return jnp.concatenate(
        [
            jnp.asarray(getattr(item, name))
            .astype(jnp.float32)
            .reshape(*jnp.shape(item.reward), -1)
            for name, _, _ in _FIELDS
        ],
        axis=-1,
    )


def unpack(rows: jax.Array) -> Transition:
    """The transitions of float32 rows (..., D) written by :func:`pack`."""
    d = (rows.shape[-1] - _FIXED_WIDTH) // 2
    lead, fields, at = rows.shape[:-1], {}, 0
    for name, shape, dtype in _FIELDS:
        shape = tuple(d if n == "obs" else n for n in shape)
        width = math.prod(shape)
        part = rows[..., at : at + width].reshape(*lead, *shape)
        fields[name] = part > 0.5 if dtype == jnp.bool_ else part.astype(dtype)
        at += width
    return Transition(**fields)


class ReplayState(NamedTuple):
    """Buffer contents plus priority blocks (unused by the uniform sampler).

    Transitions are stored packed, one float32 row per slot (:func:`pack`): an insert is one
    row write and a batch one row gather, instead of one per field (eleven of each), which
    was measured to matter at one update per environment step.
    """

    rows: jax.Array
    """float32 (N, D) packed transitions (zeros for empty slots)."""
    size: jax.Array
    """int32 () filled slots."""
    pointer: jax.Array
    """int32 () next slot to write (ring buffer)."""
    priority: jax.Array
    """float32 (N,) p_i = (|δ|+ε)^α; 0 for empty slots."""
    block_sum: jax.Array
    """float32 (N // block,) exact sums of ``priority`` per block."""
    group_sum: jax.Array
    """float32 (N // block²,) exact sums of ``block_sum`` per group of ``block`` blocks."""
    max_priority: jax.Array
    """float32 () largest priority seen (new transitions enter with it)."""

    @property
    def data(self) -> Transition:
        """Every slot's transition, unpacked (for inspection and tests)."""
        return unpack(self.rows)


class Batch(NamedTuple):
    """Sampled transitions with their slots and importance weights."""

    data: Transition
    index: jax.Array
    """int32 (B,) slots."""
    weight: jax.Array
    """float32 (B,) importance weights (ones for uniform)."""


def block_size(capacity: int) -> int:
    """Slots per priority block (and blocks per group): the power of two at or above ∛capacity."""
    return 2 ** max(1, math.ceil(math.log2(capacity) / 3))


def group_size(capacity: int) -> int:
    """Slots per group; the capacity must be a multiple of it."""
    return block_size(capacity) ** 2


def init(example: Transition, capacity: int) -> ReplayState:
    """Empty buffer shaped after one example transition; ``capacity`` must be a multiple of
    :func:`block_size` (validated by the learner config)."""
    rows = jnp.zeros((capacity, pack(example).shape[-1]), jnp.float32)
    n_blocks = capacity // block_size(capacity)
    n_groups = capacity // group_size(capacity)
    return ReplayState(
        rows=rows,
        size=jnp.int32(0),
        pointer=jnp.int32(0),
        priority=jnp.zeros((capacity,), jnp.float32),
        block_sum=jnp.zeros((n_blocks,), jnp.float32),
        group_sum=jnp.zeros((n_groups,), jnp.float32),
        max_priority=jnp.float32(1.0),
    )


def _refresh_sums(state: ReplayState, priority: jax.Array, slots: jax.Array) -> ReplayState:
    """``state`` with ``priority`` and the sums of the blocks and groups holding ``slots``
    recomputed from their children."""
    n_blocks, n_groups = state.block_sum.shape[0], state.group_sum.shape[0]
    block, per_group = priority.shape[0] // n_blocks, n_blocks // n_groups
    blocks = (slots // block).reshape(-1)
    block_sum = state.block_sum.at[blocks].set(
        pairwise_sum(priority.reshape(n_blocks, block)[blocks])
    )
    groups = blocks // per_group
    group_sum = state.group_sum.at[groups].set(
        pairwise_sum(block_sum.reshape(n_groups, per_group)[groups])
    )
    return state._replace(priority=priority, block_sum=block_sum, group_sum=group_sum)


def _descend(children: jax.Array, u: jax.Array) -> tuple[jax.Array, jax.Array]:
    """For each row of child masses (B, n) — or one row (n,) shared by all draws — and target
    mass u (B,): the child holding u, and u measured from that child's start. Empty children
    (mass 0) sit at the end of a node and are never chosen, even when rounding puts u at the
    very end."""
    cum = prefix_sum(children)
    if children.ndim == 1:  # the top level: one prefix for every draw
        cum, children = cum[None, :], children[None, :]
    k = jnp.sum(cum <= u[:, None], axis=1)
    k = jnp.clip(k, 0, jnp.maximum(jnp.sum(children > 0, axis=1) - 1, 0))
    start = cum - children
    before = (
        start[0, k] if start.shape[0] == 1 else jnp.take_along_axis(start, k[:, None], axis=1)[:, 0]
    )
    return k.astype(jnp.int32), u - before


def insert(state: ReplayState, item: Transition, active: jax.Array | bool = True) -> ReplayState:
    """Write ``item`` at the pointer with the current max priority; no-op when not ``active``."""
    capacity = state.priority.shape[0]
    slot = state.pointer
    rows = state.rows.at[slot].set(jnp.where(active, pack(item), state.rows[slot]))
    new_p = jnp.where(active, state.max_priority, state.priority[slot])
    priority = state.priority.at[slot].set(new_p)
    step = jnp.asarray(active, jnp.int32)
    state = state._replace(
        rows=rows,
        size=jnp.minimum(state.size + step, capacity),
        pointer=(state.pointer + step) % capacity,
    )
    return _refresh_sums(state, priority, slot[None])


def sample_uniform(state: ReplayState, key: jax.Array, batch_size: int) -> Batch:
    """``batch_size`` slots drawn uniformly (with replacement) from the filled part."""
    return sample_uniform_from(state, jax.random.uniform(key, (batch_size,)))


def sample_uniform_from(state: ReplayState, u: jax.Array) -> Batch:
    """Uniform draw driven by given uniforms ``u`` (B,) in [0, 1) (one slot per uniform)."""
    size = jnp.maximum(state.size, 1)
    index = jnp.minimum((u * size).astype(jnp.int32), size - 1)
    return Batch(data=unpack(state.rows[index]), index=index, weight=jnp.ones(u.shape, jnp.float32))


def probabilities(state: ReplayState) -> jax.Array:
    """P(i) = p_i / Σ p for every slot (zeros for empty slots)."""
    return state.priority / pairwise_sum(state.group_sum)


def sample_prioritized(
    state: ReplayState, key: jax.Array, batch_size: int, beta: jax.Array | float
) -> Batch:
    """Stratified proportional sampling with importance weights normalised by the batch max."""
    return sample_prioritized_from(state, jax.random.uniform(key, (batch_size,)), beta)


def sample_prioritized_from(state: ReplayState, u: jax.Array, beta: jax.Array | float) -> Batch:
    """Prioritized draw driven by given uniforms ``u`` (B,): draw j lands in the j-th of B equal
    slices of the priority mass, at relative position ``u[j]`` inside it."""
    batch_size = u.shape[0]
    n_blocks, n_groups = state.block_sum.shape[0], state.group_sum.shape[0]
    block, per_group = state.priority.shape[0] // n_blocks, n_blocks // n_groups
    total = pairwise_sum(state.group_sum)
    mass = (jnp.arange(batch_size) + u) / batch_size * total
    group, mass = _descend(state.group_sum, mass)
    blocks = state.block_sum.reshape(n_groups, per_group)[group]
    sub, mass = _descend(blocks, mass)
    blk = group * per_group + sub
    offset, _ = _descend(state.priority.reshape(n_blocks, block)[blk], mass)
    index = (blk * block + offset).astype(jnp.int32)
    prob = state.priority[index] / total
    weight = (jnp.maximum(state.size, 1) * prob) ** (-beta)
    weight = weight / jnp.max(weight)
    return Batch(data=unpack(state.rows[index]), index=index, weight=weight.astype(jnp.float32))


def update_priorities(
    state: ReplayState,
    index: jax.Array,
    td_error: jax.Array,
    alpha: float,
    eps: float,
    bonus: jax.Array | float = 0.0,
    active: jax.Array | bool = True,
) -> ReplayState:
    """Set p_i = (|δ_i| + ε + bonus_i)^α for the sampled slots (no-op when not ``active``).

    A slot drawn twice in one batch gets the same δ both times (same transition, same network),
    so duplicate writes agree.
    """
    new = (jnp.abs(td_error) + eps + bonus) ** alpha
    new = jnp.where(active, new, state.priority[index])
    state = _refresh_sums(state, state.priority.at[index].set(new), index)
    return state._replace(
        max_priority=jnp.where(
            active, jnp.maximum(state.max_priority, jnp.max(new)), state.max_priority
        ),
    )
