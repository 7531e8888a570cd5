"""The Q-network: a ReLU MLP as two pure functions over a parameter pytree.

Parameters are a tuple of ``Dense`` layers; ``init`` uses He-uniform weights (the ReLU default)
and zero biases, so every learner built from the same key starts from the same network.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


class Dense(NamedTuple):
    """One affine layer: ``x @ w + b``."""

    w: jax.Array
    """(inputs, outputs)."""
    b: jax.Array
    """(outputs,)."""


QParams = tuple[Dense, ...]


def init_mlp(key: jax.Array, sizes: tuple[int, ...]) -> QParams:
    """Layers for ``sizes = (inputs, hidden..., outputs)``, He-uniform weights, zero biases."""
    keys = jax.random.split(key, len(sizes) - 1)
    layers = []
    for k, n_in, n_out in zip(keys, sizes[:-1], sizes[1:], strict=True):
        limit = jnp.sqrt(6.0 / n_in)
        w = jax.random.uniform(k, (n_in, n_out), jnp.float32, -limit, limit)
        layers.append(Dense(w=w, b=jnp.zeros((n_out,), jnp.float32)))
    return tuple(layers)


def apply_mlp(params: QParams, x: jax.Array) -> jax.Array:
    """Q-values (..., outputs) of observations (..., inputs); ReLU between layers, linear out."""
    for layer in params[:-1]:
        x = jax.nn.relu(x @ layer.w + layer.b)
    last = params[-1]
    return x @ last.w + last.b


def weight_l2(params: QParams) -> jax.Array:
    """Σ‖W‖² over the weight matrices only (biases are not penalised, as is customary)."""
    return sum(jnp.sum(layer.w**2) for layer in params)
