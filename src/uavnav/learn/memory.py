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
from uavnav.learn.config import LearnerConfig, TrainConfig
from uavnav.learn.evaluate import FIELD_CHUNK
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
#: the new parameters and moments before the ``due`` mask (:mod:`uavnav.learn.update`), and the
#: masked results.
_UPDATE_COPIES = 6
#: Bytes per cell per map of one planning pass (:func:`uavnav.learn.planner.value_maps`): XLA's
#: temporaries (measured with ``memory_analysis`` on CPU: 38–43 bytes on 32 k and 256 k cells)
#: and the value map it returns.
PLAN_BYTES_PER_CELL = 48
#: Bytes per cell of the planner's Q of every cell (:func:`uavnav.learn.planner.q_map`: 24 of
#: output, 35 of temporaries measured so): each seed's greedy roll-out and its action field.
PLAN_Q_BYTES_PER_CELL = 60
#: Bytes per cell per seed of eval.json's ``greedy_actions`` written as indented JSON: the
#: nested list (8), its cleaned copy (8) and the encoder's chunks and text (measured: 3.55 M
#: cells took 376 MiB over the process's memory before).
JSON_BYTES_PER_CELL = 112
#: Bytes per cell of the greedy action field on the host: int64 actions, the obstacle mask's
#: result and its int64 copy.
_FIELD_BYTES = 24
#: Copies of a map's occupancy a bank holds: the grids, their stacked host copy, the device's.
_MAP_COPIES = 3
#: Bytes per cell of a map's exploring starts (:func:`uavnav.learn.bank.free_starts`): int64
#: cells from ``argwhere``, their int32 copy, the stacked copy and the device's (3 values each).
_STARTS_BYTES = 3 * (8 + 4 + 4 + 4)
#: What any run takes besides its arrays: the compiled programs (training loop, roll-outs, the
#: action field) and the compiler's own memory while it builds them. Measured: a run of 2 seeds
#: and 2 episodes on the 10×10×10 paper map peaked 276 MiB (proposed) and 301 MiB
#: (proposed-plus) over the interpreter with jax loaded.
RUNTIME_BYTES = 320 * 2**20
#: Bytes per cell of drawing one random map (a generalist's, :func:`uavnav.maps.generate`): its
#: draws and reachability search. Assumed from one measurement: 4 maps of 3.55 M cells peaked
#: 180 MiB over the rest of the estimate.
GENERATION_BYTES_PER_CELL = 64
#: Bytes per cell of a seed's belief (log-odds float32 and the known flag).
_BELIEF_BYTES = 5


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
    evaluation: bool = True,
    generates_maps: bool = False,
) -> dict[str, int]:
    """Estimated bytes of a run of ``config`` with observations of ``obs_size`` (module
    docstring), by part; every part covers all ``n_seeds`` (default: the config's seeds).

    Keys: ``parameters`` (4 copies per seed), ``replay`` (buffer rows), ``priorities``,
    ``metrics``, ``value_maps`` (the planner's V of every map, per seed), ``visits`` (count
    bonus), ``belief`` (with a sensor), ``state`` (their sum: what the training state pytree
    holds, give or take a few scalars), ``loop_copy`` (the state again, while the loop runs),
    ``update`` (gradients and optimiser temporaries), ``batch`` (a replayed batch and its
    activations), ``step`` (one step's observations), ``planning`` (the planner's sweeps over
    the bank at a target copy), ``maps`` (the bank of ``n_maps`` maps of ``grid_shape``, its
    host copies, padded copy and exploring starts' cells), ``evaluation`` (after training, with
    ``evaluation``: the greedy action field of every cell, the planner's Q of every cell per
    seed), ``eval_json`` (eval.json's action fields as JSON), ``runtime``
    (:data:`RUNTIME_BYTES`), and ``total``: the runtime, the maps and the state, plus the larger
    of the training loop's parts and the evaluation's.
    """
    seeds = len(config.seeds) if n_seeds is None else n_seeds
    cells = math.prod(grid_shape) if grid_shape is not None else 0
    held = _state_bytes(config, obs_size, seeds, n_maps, cells)
    state = sum(held.values())
    working = _loop_bytes(config, obs_size, seeds, n_maps, cells)
    maps, field, plan_q, eval_json = _bank_and_evaluation_bytes(
        config, obs_size, seeds, n_maps, grid_shape, evaluation, generates_maps
    )
    loop = state + sum(working.values())
    after = field + plan_q + eval_json
    total = RUNTIME_BYTES + maps + state + max(loop, after)
    return {
        **held,
        "state": state,
        "loop_copy": state,
        **working,
        "maps": maps,
        "evaluation": field + plan_q,
        "eval_json": eval_json,
        "runtime": RUNTIME_BYTES,
        "total": total,
    }


def _layer_width(learner: LearnerConfig) -> int:
    """Activations of one forward pass per input: every hidden unit and the Q-values."""
    return sum(learner.hidden) + _ACTIONS


def _state_bytes(
    config: TrainConfig, obs_size: int, seeds: int, n_maps: int, cells: int
) -> dict[str, int]:
    """What the training state holds, by part: parameters (online, target, Adam's two
    moments), replay rows and priority sums, metrics, value maps, visits and belief."""
    lcfg = config.learner
    if lcfg.replay == "none":
        replay = priorities = 0
    else:
        n = lcfg.buffer_size
        replay = n * row_width(obs_size) * _WORD * seeds
        tree = n + n // block_size(n) + n // group_size(n)
        priorities = tree * _WORD * seeds
    return {
        "parameters": 4 * parameter_count(obs_size, lcfg.hidden) * _WORD * seeds,
        "replay": replay,
        "priorities": priorities,
        "metrics": config.episodes * _METRICS * _WORD * seeds,
        "value_maps": seeds * n_maps * cells * _WORD if lcfg.network == "planner" else 0,
        "visits": seeds * n_maps * cells * _WORD if lcfg.count_bonus else 0,
        "belief": seeds * cells * _BELIEF_BYTES if config.sensor.kind != "none" else 0,
    }


def _loop_bytes(
    config: TrainConfig, obs_size: int, seeds: int, n_maps: int, cells: int
) -> dict[str, int]:
    """What one loop iteration holds besides the state: an update's copies, a replayed batch,
    a step's observations and (planner) a planning pass."""
    lcfg = config.learner
    # gathered rows + unpacked fields; activations of the online forward and backward pass and
    # of the target network's forward pass
    per_row = 2 * row_width(obs_size) + 3 * _layer_width(lcfg)
    planner = lcfg.network == "planner"
    return {
        "update": _UPDATE_COPIES * parameter_count(obs_size, lcfg.hidden) * _WORD * seeds,
        "batch": lcfg.effective_batch * per_row * _WORD * seeds,
        "step": 2 * obs_size * _WORD * seeds,  # this step's observation and the next one's
        "planning": seeds * n_maps * cells * PLAN_BYTES_PER_CELL if planner else 0,
    }


def _bank_and_evaluation_bytes(
    config: TrainConfig,
    obs_size: int,
    seeds: int,
    n_maps: int,
    grid_shape: tuple[int, int, int] | None,
    evaluation: bool,
    generates_maps: bool,
) -> tuple[int, int, int, int]:
    """The map bank (host copies, padded copy, exploring starts' cells, a generalist's map
    generation) and, with ``evaluation``, the greedy action field, the planner's Q of every
    cell and eval.json's fields (all 0 without a ``grid_shape``)."""
    if grid_shape is None:
        return 0, 0, 0, 0
    lcfg = config.learner
    cells = math.prod(grid_shape)
    padded = 0
    if config.observation.kind == "patch":
        k = config.observation.patch_radius
        padded = math.prod(s + 2 * k for s in grid_shape)
    starts = _STARTS_BYTES * cells if lcfg.exploring_starts else 0
    maps = n_maps * (_MAP_COPIES * cells + padded + starts + 6 * _WORD)
    if generates_maps:  # a generalist draws its maps one after another
        maps += GENERATION_BYTES_PER_CELL * cells
    field = plan_q = eval_json = 0
    if evaluation:
        chunk = min(cells, FIELD_CHUNK)
        field = _FIELD_BYTES * cells + chunk * (obs_size + _layer_width(lcfg)) * _WORD * 2
        plan_q = seeds * cells * PLAN_Q_BYTES_PER_CELL if lcfg.network == "planner" else 0
        if config.sensor.kind == "none":
            eval_json = seeds * cells * JSON_BYTES_PER_CELL
    return maps, field, plan_q, eval_json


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


def _map_sized(config: TrainConfig, obs_size: int, prefix: str) -> str:
    """A clause for an observation that grows with the map (one-hot, belief_grid), else ''."""
    kind = config.observation.kind
    if kind not in ("onehot", "belief_grid"):
        return ""
    fix = "patch" if kind == "onehot" else "belief_patch"
    return (
        f"; {prefix}observation.kind={kind!r} reads {_count(obs_size)} values on this map (it "
        f"grows with the map): use {prefix}observation.kind={fix}, a fixed few values whatever "
        "the map's size"
    )


def dominant_cause(
    config: TrainConfig,
    obs_size: int,
    parts: dict[str, int],
    n_seeds: int,
    *,
    n_maps: int = 1,
    prefix: str = "",
) -> str:
    """A sentence naming the setting behind the largest share of ``parts`` and what to change."""
    s = _seeds_text(n_seeds)
    maps = f"{n_maps} map" + ("" if n_maps == 1 else "s")
    shares = {
        "network": 2 * parts["parameters"] + parts["update"],
        "replay": 2 * (parts["replay"] + parts["priorities"]),
        "metrics": 2 * parts["metrics"],
        "batch": parts["batch"] + parts["step"],
        "planner": 2 * parts["value_maps"] + parts["planning"],
        "visits": 2 * parts["visits"],
        "belief": 2 * parts["belief"],
        "maps": parts["maps"],
        "evaluation": parts["evaluation"],
        "eval_json": parts["eval_json"],
    }
    top = max(shares, key=shares.__getitem__)
    size = format_bytes(shares[top])
    grows = _map_sized(config, obs_size, prefix)
    learner_setting = _learner_cause(top, config, obs_size, size, s, grows, prefix)
    if learner_setting is not None:
        return learner_setting
    return _map_cause(top, config, parts, size, s, maps, grows, prefix)


def _learner_cause(
    top: str, config: TrainConfig, obs_size: int, size: str, s: str, grows: str, prefix: str
) -> str | None:
    """The sentence for a ``top`` share that a learner setting sets (network, replay, metrics,
    batch), else None."""
    lcfg = config.learner
    fewer = f"fewer seeds or a smaller {prefix}learner.hidden"
    if top == "network":
        hidden = list(lcfg.hidden)
        return (
            f"{prefix}learner.hidden={hidden} makes {_count(weight_count(obs_size, lcfg.hidden))} "
            f"weights ({size} for the online and target networks, Adam's two moments and one "
            f"update's gradients, {s}){grows}; use {fewer}"
        )
    if top == "replay":
        return (
            f"{prefix}learner.buffer_size={lcfg.buffer_size} makes {size} of replay buffer "
            f"({lcfg.buffer_size} rows × {row_width(obs_size)} float32 values, {s}, twice "
            f"while the loop runs){grows}; use a smaller {prefix}learner.buffer_size or fewer "
            "seeds"
        )
    if top == "metrics":
        return f"{prefix}episodes={config.episodes} makes {size} of per-episode metrics ({s})"
    if top == "batch":
        return (
            f"{prefix}learner.batch_size={lcfg.batch_size} makes {size} of replayed batch, "
            f"activations and step observations ({s}){grows}; use a smaller "
            f"{prefix}learner.batch_size"
        )
    return None


def _map_cause(
    top: str,
    config: TrainConfig,
    parts: dict[str, int],
    size: str,
    s: str,
    maps: str,
    grows: str,
    prefix: str,
) -> str:
    """The sentence for a ``top`` share that grows with the maps (planner, visits, belief, the
    bank, eval.json, the greedy evaluation)."""
    lcfg = config.learner
    if top == "planner":
        return (
            f"{prefix}learner.network='planner' plans on every cell of every training map: "
            f"{format_bytes(2 * parts['value_maps'])} of value maps ({maps} × {s}, twice while "
            f"the loop runs) and {format_bytes(parts['planning'])} for one planning pass over "
            f"them; use {prefix}learner.network=mlp with {prefix}observation.kind=patch (its "
            "network does not grow with the map), a coarser map, fewer training maps or seeds"
        )
    if top == "visits":
        return (
            f"{prefix}learner.count_bonus=true counts visits of every cell of {maps} ({size}, "
            f"{s}); switch it off or use fewer seeds"
        )
    if top == "belief":
        return f"the belief of every cell makes {size} ({s}); use a coarser map or fewer seeds"
    if top == "maps":
        starts = " and their exploring starts' free cells" if lcfg.exploring_starts else ""
        return (
            f"a bank of {maps} of this size makes {size} (host and device copies{starts}); use "
            f"fewer training maps or a coarser map"
            + (f", or {prefix}learner.exploring_starts=false" if starts else "")
        )
    if top == "eval_json":
        return (
            f"eval.json's greedy action field of every cell makes {size} written as JSON "
            f"({s}); use fewer seeds or a coarser map"
        )
    if grows:
        return f"the greedy evaluation of every cell after training makes {size}{grows}"
    return (
        f"the greedy evaluation of every cell after training makes {size} "
        f"({prefix}observation.kind={config.observation.kind!r}, {s}); use fewer seeds or a "
        "coarser map"
    )


def check_training_memory(
    config: TrainConfig,
    obs_size: int,
    n_seeds: int | None = None,
    *,
    n_maps: int = 1,
    grid_shape: tuple[int, int, int] | None = None,
    evaluation: bool = True,
    generates_maps: bool = False,
    prefix: str = "",
    limit: int | None = None,
) -> dict[str, int]:
    """Refuse (ConfigError) a run whose :func:`training_memory_bytes` total exceeds ``limit``
    (default :func:`memory_limit_bytes`); returns the estimate. ``evaluation``: whether the
    run evaluates every cell after training (``train``, ``compare``; not a generalist, and not
    the training loop alone). ``prefix`` is put before the field names in the message
    (``"train."`` for a generalist config)."""
    seeds = len(config.seeds) if n_seeds is None else n_seeds
    parts = training_memory_bytes(
        config,
        obs_size,
        seeds,
        n_maps=n_maps,
        grid_shape=grid_shape,
        evaluation=evaluation,
        generates_maps=generates_maps,
    )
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
            f"limit of {format_bytes(cap)}{where}: {cause}"
        )
    return parts
