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


def fourier_features(x: jax.Array, octaves: int) -> jax.Array:
    """[x, sin(2^k·π·x), cos(2^k·π·x)] for k < ``octaves`` (x unchanged when 0).

    A small ReLU MLP on three coordinates draws smooth functions; a value function has sharp
    edges along walls (a cell on either side of a cup's wall is 1 move or 20 moves from the
    goal). Sines of rising frequency let it draw them (Tancik et al. 2020).
    """
    if octaves == 0:
        return x
    scales = jnp.pi * 2.0 ** jnp.arange(octaves, dtype=jnp.float32)
    z = (x[..., :, None] * scales).reshape(*x.shape[:-1], -1)
    return jnp.concatenate([x, jnp.sin(z), jnp.cos(z)], axis=-1)


def encoded_size(inputs: int, octaves: int) -> int:
    """Width of :func:`fourier_features` of ``inputs`` values."""
    return inputs * (1 + 2 * octaves)


def q_values(params: QParams, x: jax.Array, octaves: int = 0) -> jax.Array:
    """Q-values of observations (..., inputs), through Fourier features when ``octaves`` > 0."""
    return apply_mlp(params, fourier_features(x, octaves))


def weight_l2(params: QParams) -> jax.Array:
    """Σ‖W‖² over the weight matrices only (biases are not penalised, as is customary)."""
    return sum(jnp.sum(layer.w**2) for layer in params)
