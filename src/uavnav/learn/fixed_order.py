"""Sums in a fixed order, so a seed's run is bit-identical alone and inside any vmapped batch.

XLA picks a reduction's summation order itself, and the order can change with the shapes around
it: with XLA:CPU's default (YNNPACK) fusions, the priority sums of a seed trained alone (vmap
width 1) were measured one ulp away from the same seed's sums in a batch, and the two runs then
drifted apart. Sums written as a fixed tree of elementwise adds have one order everywhere; the
learner uses them wherever a sum feeds back into training (replay priorities) or into reported
metrics (the TD loss). They are also faster than a masked-sum prefix at these sizes.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def pairwise_sum(x: jax.Array) -> jax.Array:
    """Sum along the last axis by repeated halving (zero-padded to a power of two)."""
    n = x.shape[-1]
    width = 1 << max(0, (n - 1).bit_length())
    if width != n:  # pad with exact zeros to a power of two
        x = jnp.concatenate([x, jnp.zeros((*x.shape[:-1], width - n), x.dtype)], axis=-1)
    while x.shape[-1] > 1:
        half = x.shape[-1] // 2
        x = x[..., :half] + x[..., half:]
    return x[..., 0]


def prefix_sum(x: jax.Array) -> jax.Array:
    """Inclusive prefix sums along the last axis (Hillis–Steele: log₂ n shifted elementwise
    adds, fast for ∛N-wide nodes and, like :func:`pairwise_sum`, in a fixed order)."""
    n = x.shape[-1]
    shift = 1
    while shift < n:
        pad = jnp.zeros((*x.shape[:-1], shift), x.dtype)
        x = x + jnp.concatenate([pad, x[..., : n - shift]], axis=-1)
        shift *= 2
    return x
