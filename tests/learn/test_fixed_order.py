"""Fixed-order sums: correct sums, and the same bits at every vmap width."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.learn.fixed_order import pairwise_sum, prefix_sum


@pytest.mark.parametrize("n", [1, 2, 3, 7, 16, 33])
def test_pairwise_sum_is_the_sum_for_any_length(n: int) -> None:
    x = np.random.default_rng(n).uniform(-5, 5, size=(4, n)).astype(np.float32)
    got = np.asarray(pairwise_sum(jnp.asarray(x)))
    exact = [math.fsum(row.astype(np.float64)) for row in x]
    np.testing.assert_allclose(got, exact, rtol=0, atol=1e-5 * n)
    if n == 3:  # by hand: [a, b, c, 0] halves to [a + c, b + 0], then (a + c) + b
        a, b, c = x[0].astype(np.float32)
        assert got[0] == np.float32(np.float32(a + c) + b)


@pytest.mark.parametrize("n", [1, 5, 32])
def test_prefix_sum_matches_cumsum(n: int) -> None:
    x = np.random.default_rng(n).uniform(0, 3, size=(3, n)).astype(np.float32)
    np.testing.assert_allclose(prefix_sum(jnp.asarray(x)), np.cumsum(x, axis=1), rtol=1e-6)


def test_sums_have_the_same_bits_alone_and_in_a_batch() -> None:
    # The property the learner relies on: a lane's result does not depend on the batch width.
    x = jnp.asarray(np.random.default_rng(0).lognormal(0, 3, size=(64, 32)), jnp.float32)

    def both(v: jax.Array) -> tuple[jax.Array, jax.Array]:
        return pairwise_sum(v), prefix_sum(v)

    alone = jax.jit(jax.vmap(both))(x[None])
    batch = jax.jit(jax.vmap(both))(jnp.stack([x, x[::-1], x]))
    for a, b in zip(alone, batch, strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[0], b[2])
