"""How much memory a training run will need, estimated before anything is allocated or compiled.

A run holds, per seed (all seeds live side by side under ``vmap``):

- the parameters four times: online network, target network and Adam's two moments;
- the replay buffer: ``buffer_size`` packed float32 rows of ``2·obs + 23`` values
  (:func:`uavnav.learn.replay.pack`) and its priority tree (slot, block and group sums; built for
  every replay kind, the uniform sampler just ignores it);
- the per-episode metrics: ``episodes × 6`` float32.

The compiled loop does not donate its input, so while it runs the state exists twice (input and
output); one update also holds the gradients, Adam's updates and their masked copies (counted as
six more copies of the parameters) and a replayed batch with its activations. Shared by all
seeds: the bank of maps (and its padded copy for patch observations) and the greedy evaluation
of every cell after training.

Measured on CPU (2 seeds, ``ru_maxrss`` growth over the interpreter's): a buffer of 2²¹ rows
(state 480 MiB) peaked at 2.4× the state, hidden ``[4096, 4096]`` (state 517 MiB) at 3.3×;
:func:`training_memory_bytes` says 2.0× and 3.5×.

:func:`check_training_memory` refuses a run whose estimate exceeds :func:`memory_limit_bytes`
(:data:`MEMORY_FRACTION` of the machine's memory), with a :class:`~uavnav.errors.ConfigError`
that names the setting behind the largest share.
"""

from __future__ import annotations

import itertools
import math
import os
from pathlib import Path

from uavnav.errors import ConfigError
from uavnav.learn.config import TrainConfig
from uavnav.learn.replay import _FIXED_WIDTH, block_size, group_size

#: Share of the machine's memory (physical, or the container's limit when lower) that the
#: estimate of one training run may reach. The rest is left to the operating system, other
#: processes and the compiler's temporaries the estimate does not count. A normal run (the
#: paper's map, hidden (64, 64), buffer 16384, 16 seeds: 68 MiB; the generalist defaults:
#: 36 MiB) is far below it on any machine.
MEMORY_FRACTION = 0.5

#: Memory assumed when neither the physical memory nor a container limit can be read.
FALLBACK_MEMORY_BYTES = 8 * 2**30

#: Where a container's memory limit is read (cgroup v2, then v1); "max" or a huge value: none.
CGROUP_LIMIT_FILES = (
    "/sys/fs/cgroup/memory.max",
    "/sys/fs/cgroup/memory/memory.limit_in_bytes",
)

#: float32 / int32.
_WORD = 4
#: Outputs of the Q-network (one per action).
_ACTIONS = 6
#: Columns of the per-episode metrics arrays (EpisodeMetrics).
_METRICS = 6
#: Copies of the parameters held by one update besides the state: gradients, Adam's updates,
#: the new parameters and moments before the ``do_update`` mask, and the masked results.
_UPDATE_COPIES = 6


def network_input_size(config: TrainConfig, grid_shape: tuple[int, ...]) -> int:
    """Width of what the network sees on maps of ``grid_shape``: the observation, through
    Fourier features when they are on (the buffer stores it so, too)."""
    from uavnav.learn.networks import encoded_size

    if config.learner.network == "planner" and config.sensor.kind != "none":
        from uavnav.learn.belief_planner import input_size

        return input_size(config.learner.plan_kernel)  # what the planner on a belief stores
    return encoded_size(config.observation.size(grid_shape), config.learner.input_octaves)


def machine_memory_bytes() -> int:
    """Physical memory, or the cgroup (container) limit when that is lower; the fallback when
    neither can be read."""
    physical: int | None = None
    try:
        physical = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):
        physical = None
    limits = [physical] if physical and physical > 0 else []
    for path in CGROUP_LIMIT_FILES:
        try:
            text = Path(path).read_text().strip()
        except OSError:
            continue
        if text.isdigit() and 0 < int(text) < 2**60:
            limits.append(int(text))
    return min(limits) if limits else FALLBACK_MEMORY_BYTES


def memory_limit_bytes() -> int:
    """The most a training run's estimate may reach: :data:`MEMORY_FRACTION` of the machine."""
    return int(MEMORY_FRACTION * machine_memory_bytes())


def parameter_count(obs_size: int, hidden: tuple[int, ...]) -> int:
    """Weights and biases of the MLP ``obs_size → hidden… → 6``."""
    sizes = (obs_size, *hidden, _ACTIONS)
    return sum(n_in * n_out + n_out for n_in, n_out in itertools.pairwise(sizes))


def weight_count(obs_size: int, hidden: tuple[int, ...]) -> int:
    """Weights (without biases) of the MLP."""
    sizes = (obs_size, *hidden, _ACTIONS)
    return sum(n_in * n_out for n_in, n_out in itertools.pairwise(sizes))


def row_width(obs_size: int) -> int:
    """float32 values in one packed replay row."""
    return 2 * obs_size + _FIXED_WIDTH


def training_memory_bytes(
    config: TrainConfig,
    obs_size: int,
    n_seeds: int | None = None,
    *,
    n_maps: int = 1,
    grid_shape: tuple[int, int, int] | None = None,
) -> dict[str, int]:
    """Estimated bytes of a run of ``config`` with observations of ``obs_size`` (module
    docstring), by part; every part covers all ``n_seeds`` (default: the config's seeds).

    Keys: ``parameters`` (4 copies per seed), ``replay`` (buffer rows), ``priorities``,
    ``metrics``, ``state`` (their sum: what the training state pytree holds, give or take a
    few scalars), ``loop_copy`` (the state again, while the loop runs), ``update`` (gradients
    and optimiser temporaries), ``batch`` (a replayed batch and its activations), ``maps``
    (the bank of ``n_maps`` maps of ``grid_shape``), ``evaluation`` (Q-values of every cell)
    and ``total``.
    """
    lcfg = config.learner
    seeds = len(config.seeds) if n_seeds is None else n_seeds
    n_params = parameter_count(obs_size, lcfg.hidden)
    width = row_width(obs_size)
    if lcfg.replay == "none":
        replay = priorities = 0
    else:
        n = lcfg.buffer_size
        replay = n * width * _WORD * seeds
        tree = n + n // block_size(n) + n // group_size(n)
        priorities = tree * _WORD * seeds
    parameters = 4 * n_params * _WORD * seeds
    metrics = config.episodes * _METRICS * _WORD * seeds
    state = parameters + replay + priorities + metrics
    batch_size = lcfg.effective_batch
    layers = sum(lcfg.hidden) + _ACTIONS
    # gathered rows + unpacked fields; activations of the online forward and backward pass and
    # of the target network's forward pass
    batch = batch_size * (2 * width + 3 * layers) * _WORD * seeds
    update = _UPDATE_COPIES * n_params * _WORD * seeds
    maps = evaluation = 0
    if grid_shape is not None:
        cells = math.prod(grid_shape)
        padded = cells
        if config.observation.kind == "patch":
            k = config.observation.patch_radius
            padded = math.prod(s + 2 * k for s in grid_shape)
        maps = n_maps * (cells + padded + 6 * _WORD)
        evaluation = cells * (obs_size + layers) * _WORD
    total = 2 * state + update + batch + maps + evaluation
    return {
        "parameters": parameters,
        "replay": replay,
        "priorities": priorities,
        "metrics": metrics,
        "state": state,
        "loop_copy": state,
        "update": update,
        "batch": batch,
        "maps": maps,
        "evaluation": evaluation,
        "total": total,
    }


def format_bytes(n: float) -> str:
    """``12.3 GiB`` style."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    raise AssertionError("unreachable")


def _count(n: int) -> str:
    """``2.5e9`` for large counts, the number itself below 10 000."""
    if n < 10_000:
        return str(n)
    mantissa, exponent = f"{n:.1e}".split("e")
    return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"


def _seeds_text(seeds: int) -> str:
    return f"{seeds} seed" + ("" if seeds == 1 else "s")


def dominant_cause(
    config: TrainConfig,
    obs_size: int,
    parts: dict[str, int],
    n_seeds: int,
    *,
    n_maps: int = 1,
    prefix: str = "",
) -> str:
    """A sentence naming the setting behind the largest share of ``parts``."""
    lcfg = config.learner
    s = _seeds_text(n_seeds)
    shares = {
        "network": 2 * parts["parameters"] + parts["update"],
        "replay": 2 * (parts["replay"] + parts["priorities"]),
        "metrics": 2 * parts["metrics"],
        "batch": parts["batch"],
        "maps": parts["maps"],
        "evaluation": parts["evaluation"],
    }
    top = max(shares, key=shares.__getitem__)
    size = format_bytes(shares[top])
    if top == "network":
        hidden = list(lcfg.hidden)
        return (
            f"{prefix}learner.hidden={hidden} makes {_count(weight_count(obs_size, lcfg.hidden))} "
            f"weights ({size} for the online and target networks, Adam's two moments and one "
            f"update's gradients, {s})"
        )
    if top == "replay":
        return (
            f"{prefix}learner.buffer_size={lcfg.buffer_size} makes {size} of replay buffer "
            f"({lcfg.buffer_size} rows × {row_width(obs_size)} float32 values, {s}, twice "
            "while the loop runs)"
        )
    if top == "metrics":
        return f"{prefix}episodes={config.episodes} makes {size} of per-episode metrics ({s})"
    if top == "batch":
        return (
            f"{prefix}learner.batch_size={lcfg.batch_size} makes {size} of replayed batch and "
            f"activations ({s})"
        )
    if top == "maps":
        return f"a bank of {n_maps} training maps makes {size}"
    return (
        f"{prefix}observation.kind={config.observation.kind!r} makes {size} to evaluate every "
        f"cell (observations of {obs_size} values)"
    )


def check_training_memory(
    config: TrainConfig,
    obs_size: int,
    n_seeds: int | None = None,
    *,
    n_maps: int = 1,
    grid_shape: tuple[int, int, int] | None = None,
    prefix: str = "",
    limit: int | None = None,
) -> dict[str, int]:
    """Refuse (ConfigError) a run whose :func:`training_memory_bytes` total exceeds ``limit``
    (default :func:`memory_limit_bytes`); returns the estimate. ``prefix`` is put before the
    field names in the message (``"train."`` for a generalist config)."""
    seeds = len(config.seeds) if n_seeds is None else n_seeds
    parts = training_memory_bytes(config, obs_size, seeds, n_maps=n_maps, grid_shape=grid_shape)
    cap = memory_limit_bytes() if limit is None else limit
    if parts["total"] > cap:
        cause = dominant_cause(config, obs_size, parts, seeds, n_maps=n_maps, prefix=prefix)
        where = (
            f" ({MEMORY_FRACTION:.0%} of this machine's {format_bytes(machine_memory_bytes())}, "
            "uavnav.learn.memory.MEMORY_FRACTION)"
            if limit is None
            else ""
        )
        raise ConfigError(
            f"training would need an estimated {format_bytes(parts['total'])}, more than the "
            f"limit of {format_bytes(cap)}{where}: {cause}; use a smaller {prefix}learner.hidden "
            f"or {prefix}learner.buffer_size, or fewer seeds"
        )
    return parts
