"""The planner's value iteration solved to its fixed point, fast: directional Gauss–Seidel.

:func:`uavnav.learn.planner.value_iteration` runs a fixed number of synchronous (Jacobi) sweeps
from V = 0, so a value travels one cell per sweep: a cell *d* moves from the goal needs *d*
sweeps, and on a 3.5 M-cell map paths are thousands of moves long. The Bellman operator

    ``V(c) = max_a Q_a(c)``, ``Q_a(c) = W(c + a)``, ``W(c) = r(c) + g(c)·V(c)``, ``g = γ·κ``

is a contraction when ``g < 1``, so it has one fixed point whatever the start; this module
reaches it in a number of rounds that grows with the number of *turns* of the optimal paths,
not their length ("fast sweeping", Zhao 2005):

- a **pass** updates the grid plane by plane along one axis in one direction, each plane from
  the plane just updated before it (Gauss–Seidel), the other moves from the values at the start
  of the pass (Jacobi). Along the pass a value then crosses the whole grid at once. The update
  of a plane is ``W_i = max(a_i, r_i + g_i·W_{i−1})`` (``a_i`` the best of the other moves,
  entered), one :func:`jax.lax.scan` over the planes. A pass runs on V laid out with its axis
  leading (the scan's own axis) and the longest other axis innermost (:func:`pass_order`): V
  goes from one axis's layout to the next's, one transpose per axis, both passes along it
  work in that layout, and r, g and the border mask are laid out once per solve, not moved per
  pass (the same arithmetic per cell as moving every array per pass, so the same values bit
  for bit, and 1.1–1.4× faster a solve at 60×60×30; the innermost axis another 1.15–1.2× a
  decision there). (Measured and not taken, on the CPU at
  60×60×30: the scan's ``unroll`` = 2, 4, 8 — the same values, 1.5–2.5× slower; ``unroll`` over
  all planes — 2.5–5× slower and 50 s to compile; :func:`jax.lax.associative_scan` of the maps
  ``x ↦ max(a, b + g·x)``, which compose, a pass in log depth — 2× slower than the scan for one
  pass, 12× for a round of six; at 487×187×39, skipping the planes with no changed value in
  or next to them since the last pass — the same bits, 0.86–0.91× the decision time, but
  its scan step, reading its own planes, compiles 1.5–2.3× slower (1.6–1.7× without the
  skip); that skip in place in a ``fori_loop`` — XLA copies V per plane, 13–15× slower; other
  orders of the six passes — as many passes or more; docs/generalist.md.)
- a **round** is the six passes (each axis forwards and backwards); rounds repeat in a
  :func:`jax.lax.while_loop` until no value changes by more than the tolerance, or the cap;
- the start is a **lower bound** of the fixed point: per cell the best of bouncing forever
  between it and one neighbour (and, where a move leaves the grid, of that move forever). From
  below, values only rise and a rise travels along a pass (the max picks it up); the bound is
  already the fixed point in any pocket the goal cannot be reached from, where sweeps from 0
  would creep down at γ per sweep.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

#: Stands for "no such move" (−∞ without ∞'s arithmetic: 0·(−∞) is NaN).
NO_MOVE = -1e30


class FixedPoint(NamedTuple):
    """The converged values and how the solve went."""

    value: jax.Array
    """V (R, C, A)."""
    rounds: jax.Array
    """() int32: rounds of six passes run."""
    change: jax.Array
    """() the largest change of a value in the last round."""


def border_mask(shape: tuple[int, ...]) -> jax.Array:
    """bool (R, C, A): cells with at least one move off the grid."""
    mask = jnp.zeros(shape, bool)
    for axis, n in enumerate(shape):
        edge = jnp.zeros((n,), bool).at[0].set(True).at[n - 1].set(True)
        mask = mask | jnp.expand_dims(edge, [a for a in range(len(shape)) if a != axis])
    return mask


def _off_grid(stay: jax.Array, gamma: float, stays: bool, value: jax.Array) -> jax.Array:
    return stay + gamma * value if stays else jnp.broadcast_to(stay, value.shape)


def lower_bound(
    reward: jax.Array, gain: jax.Array, stay: jax.Array, gamma: float, stays: bool
) -> jax.Array:
    """V (R, C, A) of the best of a few fixed policies from each cell: go to a neighbour n and
    back forever, ``(r_n + g_n·r_c) / (1 − g_n·g_c)``; at the border also the off-grid move
    forever. A policy's value is a lower bound of the optimal one."""
    bound = jnp.full(reward.shape, NO_MOVE, jnp.float32)
    for axis in range(reward.ndim):
        for step in (1, -1):
            r_n, g_n = (_neighbour(x, axis, step, NO_MOVE) for x in (reward, gain))
            denominator = 1.0 - g_n * gain
            cycle = (r_n + g_n * reward) / jnp.maximum(denominator, 1e-6)
            ok = (r_n > NO_MOVE / 2) & (denominator > 1e-6)
            bound = jnp.maximum(bound, jnp.where(ok, cycle, NO_MOVE))
    endless = stay / (1.0 - gamma) if gamma < 1.0 else jnp.float32(NO_MOVE)
    forever = endless if stays else stay
    return jnp.where(border_mask(reward.shape), jnp.maximum(bound, forever), bound)


def _neighbour(x: jax.Array, axis: int, step: int, fill: float) -> jax.Array:
    """x(c + step·e_axis), ``fill`` where that leaves the grid."""
    n = x.shape[axis]
    pad = [(0, 0)] * x.ndim
    pad[axis] = (0, 1) if step > 0 else (1, 0)
    padded = jnp.pad(x, pad, constant_values=fill)
    start = 1 if step > 0 else 0
    return jax.lax.slice_in_dim(padded, start, start + n, axis=axis)


def pass_order(axis: int, shape: tuple[int, ...]) -> tuple[int, ...]:
    """The axes of the layout a pass along ``axis`` runs in: ``axis`` first, then the others
    from the shortest to the longest (ties in grid order), so the longest is innermost. The
    grid's last axis (altitude, often the shortest) innermost made a pass slower: at 487×187×39
    11.9 ms with (487, 187, 39) against 11.2 ms with (487, 39, 187), at 60×60×30 0.42 ms with
    (60, 60, 30) against 0.36 ms with (60, 30, 60) (best of 7, interleaved, load 4)."""
    others = sorted((a for a in range(len(shape)) if a != axis), key=lambda a: (shape[a], a))
    return (axis, *others)


def relayout(order: tuple[int, ...], to: tuple[int, ...]) -> tuple[int, ...]:
    """The permutation that takes an array laid out in ``order`` (its axis i is the grid's
    axis ``order[i]``) to the layout ``to``."""
    return tuple(order.index(a) for a in to)


def _pass(
    value: jax.Array,
    reward: jax.Array,
    gain: jax.Array,
    off: jax.Array,
    step: int,
) -> jax.Array:
    """One Gauss–Seidel pass along the leading axis in direction ``step``: V after it, in the
    layout of ``value`` (that of ``reward``, ``gain`` and ``off`` too: :func:`pass_order`).
    ``off`` is the off-grid move's Q per cell (NO_MOVE where none leaves the grid). The
    neighbours' W are slices of W padded once with NO_MOVE (the same values as
    :func:`_neighbour`, which pads per shift: 1.4× faster a solve at 60×60×30)."""
    padded = jnp.pad(reward + gain * value, 1, constant_values=NO_MOVE)  # W, NO_MOVE around
    others = off
    for ax in range(value.ndim):
        for s in (1, -1):
            if ax == 0 and s == -step:
                continue  # the move back along the pass: from the plane just updated
            at = [slice(1, n + 1) for n in value.shape]
            at[ax] = slice(1 + s, 1 + s + value.shape[ax])
            others = jnp.maximum(others, padded[tuple(at)])  # W(c + s·e_ax)
    best_entry = reward + gain * others

    def plane(before: jax.Array, x: tuple[jax.Array, ...]) -> tuple[jax.Array, jax.Array]:
        best_entry, r, g, others = x  # ``before``: W of the plane just updated (NO_MOVE: none)
        return jnp.maximum(best_entry, r + g * before), jnp.maximum(others, before)

    first = jnp.full(value.shape[1:], NO_MOVE, jnp.float32)
    return jax.lax.scan(plane, first, (best_entry, reward, gain, others), reverse=step < 0)[1]


def solve(
    reward: jax.Array,
    carry: jax.Array,
    stay: jax.Array,
    gamma: float,
    stays: bool,
    tolerance: float,
    max_rounds: int,
) -> FixedPoint:
    """The fixed point of the planner's Bellman operator (module docstring), to ``tolerance``
    (the largest change of a value in a round), after at most ``max_rounds`` rounds.

    ``reward`` r (R, C, A) and ``carry`` κ (R, C, A) are the cell terms, ``stay`` the reward of a
    move off the grid, ``stays`` whether the agent then stays (its Q ``stay + γ·V``) or the
    episode ends (``stay``)."""
    reward = reward.astype(jnp.float32)
    gain = (gamma * carry).astype(jnp.float32)
    grid = tuple(range(reward.ndim))
    orders = [pass_order(axis, reward.shape) for axis in grid]
    border = border_mask(reward.shape)
    laid = [tuple(jnp.transpose(x, order) for x in (reward, gain, border)) for order in orders]

    def one_round(value: jax.Array) -> jax.Array:
        """A round on V laid out for the first axis's passes, from layout to layout: one
        transpose per axis."""
        for i, (order, (r, g, edge)) in enumerate(zip(orders, laid, strict=True)):
            if i > 0:
                value = jnp.transpose(value, relayout(orders[i - 1], order))
            for step in (1, -1):
                off = jnp.where(edge, _off_grid(stay, gamma, stays, value), NO_MOVE)
                value = _pass(value, r, g, off, step)
        return jnp.transpose(value, relayout(orders[-1], orders[0]))

    def go_on(state: tuple[jax.Array, jax.Array, jax.Array]) -> jax.Array:
        _, rounds, change = state
        return (rounds < max_rounds) & (change > tolerance)

    def body(state: tuple[jax.Array, jax.Array, jax.Array]):
        value, rounds, _ = state
        new = one_round(value)
        return new, rounds + 1, jnp.max(jnp.abs(new - value))

    start = jnp.transpose(lower_bound(reward, gain, stay, gamma, stays), orders[0])
    value, rounds, change = jax.lax.while_loop(
        go_on, body, (start, jnp.int32(0), jnp.float32(jnp.inf))
    )
    return FixedPoint(jnp.transpose(value, relayout(orders[0], grid)), rounds, change)
