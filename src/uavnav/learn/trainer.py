"""What ``make_train`` hands back: the compiled functions of one training configuration, and
the XLA options they are compiled with so that a seed's bits do not depend on its batch.

:mod:`uavnav.learn.train` builds a :class:`Trainer`; the run jobs (``uavnav train``,
``compare``, ``train-generalist``) and the tests drive it: ``init`` the seeds, then
``run_until`` or ``advance`` them, checkpointing the state in between.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import jax
import jax.numpy as jnp

from uavnav.learn.config import TrainConfig
from uavnav.learn.state import TrainState


@dataclass(frozen=True)
class Trainer:
    """The compiled functions of one configuration (see module docstring)."""

    config: TrainConfig
    init: Callable[[jax.Array], TrainState]
    """keys (S, 2) → batched state."""
    run_until: Callable[[TrainState, jax.Array], TrainState]
    """Advance every seed to the given episode count."""
    advance: Callable[[TrainState, jax.Array], TrainState]
    """Run up to the given number of loop iterations, each seed until it has done all its
    episodes: no seed waits for another before the very end of the run."""
    greedy_q: Callable[[TrainState, jax.Array], jax.Array]
    """(S, ...) Q-values of observations for every seed."""

    def train(self, keys: jax.Array) -> TrainState:
        """A whole run for the seeds' keys."""
        return self.run_until(self.init(keys), jnp.int32(self.config.episodes))


#: XLA options of the compiled training loop. XLA:CPU hands matrix products and reductions to
#: YNNPACK fusions by default, and those were measured to round differently at vmap width 1
#: than at widths ≥ 2 (a seed trained alone drifted from the same seed in a batch after its
#: first update). With them off, XLA's own kernels give a seed the same bits alone, in any
#: batch, and in chunks; measured on this machine at no cost in speed (bench/train_speed.py).
#: The sums that feed back into training are also written in a fixed order
#: (:mod:`uavnav.learn.fixed_order`), so this does not rest on XLA's choices alone.
SEED_EXACT_COMPILER_OPTIONS: dict[str, str] = {"xla_cpu_experimental_ynn_fusion_type": ""}
