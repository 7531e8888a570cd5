"""Beyond one map: train a generalist on a distribution of random maps, judge it on unseen ones.

The paper trains and tests on one map, with the agent's coordinates as its observation, so its
network memorises that map. A *generalist* sees the local occupancy patch and the vector to the
goal (``observation.kind = "patch"``) and trains on a bank of random maps, one drawn per episode.

Seed split (maps are pure functions of ``(RandomMapConfig, seed)``):

- training maps use seeds ``[map_seed_offset, map_seed_offset + train_maps)``, which must lie
  below :data:`HELD_OUT_SEED_BASE`;
- held-out maps use seeds ``HELD_OUT_SEED_BASE, HELD_OUT_SEED_BASE + 1, …`` (≥ 1 000 000), so an
  evaluation never meets a training map.

Held-out evaluation runs the greedy policy (with the tie-break where the learner uses it) on all
maps and all trained seeds at once: the maps are stacked into one bank and a rollout is one
``lax.scan`` of ``max_steps`` steps under ``vmap`` over seeds and maps. Each tie-break policy is
judged plain and with a per-episode *visit memory* (the tie-break prefers the least-visited
candidate), next to two references that involve no learning: the rule alone (δ = ∞, the valid
neighbour nearest the goal) without and with the memory. ``rule_agreement`` is the share of moves
in which a policy did what the rule alone would have done.

Measured (2-core CPU shared with other work, pinned to one core; maps 20×20×10 at 20 %,
100 held-out maps; defaults of :func:`generalist_config`: proposed switches plus
GENERALIST_LEARNER, patch radius 1, 2048 training maps, 12 000 episodes, δ 20)::

    uavnav train-generalist --out /tmp/gen/final --no-progress          # 74 s wall, one seed
    uavnav evaluate /tmp/gen/final --maps 'shape=[20,20,10],density=0.2' --count 100 \
        --out /tmp/gen/final_eval.json                                   # [--delta 5 | inf]

=============================== ======= ========= ============================ ==========
row                             success timeouts  steps / A* mean/median/p90   as rule
=============================== ======= ========= ============================ ==========
proposed                        84 %    16 %      1.008 / 1.000 / 1.000        98.9 %
proposed + visit memory         100 %   0 %       1.063 / 1.000 / 1.231        99.9 %
rule only                       85 %    15 %      1.009 / 1.000 / 1.043        100 %
rule only + visit memory        100 %   0 %       1.062 / 1.000 / 1.231        100 %
proposed, δ 5                   17 %    83 %      1.113 / 1.100 / 1.209        36.9 %
proposed, δ 5 + visit memory    64 %    36 %      1.546 / 1.392 / 2.225        35.0 %
=============================== ======= ========= ============================ ==========

Since training skips the updates ``train_every`` leaves out (instead of masking them), the same
run takes 55 s and ends in a bit-identical checkpoint. No row collided. With ``--delta inf``
both policy rows equal the rule rows exactly. Two training seeds (``--seeds 2``, 89 s) give the
same picture: 83.5 % plain (84 and 83 per seed), 100 % with the memory (mean 1.063), moves as
the rule 97.7 % / 99.8 %; at δ 5: 23.5 % and 71.5 %.

So the visit memory removes every failure (the memoryless policy cycled in dead ends) and meets
the issue's goal (≥ 90 % success, mean steps within 10 % of A*), but at the default δ = 20 the
geometric rule, not the learned Q, makes nearly every decision: the rule alone does as well,
and where Q does decide (δ 5) it does worse.

The paper's claim that L2 helps the agent generalise, tested where the learned values decide
(δ 5; two seeds each, ``train-generalist --seeds 2 --set train.learner.l2=λ``, 100 held-out
maps; success plain / with visit memory, per seed in brackets)::

    λ = 0       24.5 % (23, 26)    65.0 % (60, 70)
    λ = 1e-4    23.5 % (17, 30)    71.5 % (64, 79)      the default (assumed, as on one map)
    λ = 1e-3    37.5 % (41, 34)    78.0 % (80, 76)
    λ = 1e-2    10.5 % (3, 18)     38.5 % (28, 49)

A moderate penalty (1e-3) helped on both seeds and a strong one hurt; at δ 20 every λ gave
83.5–85 % plain and 100 % with the memory. Two seeds are a hint, not a result.

Earlier runs (not re-measured): 512 maps with learning rate 5e-4, 83 %; the plain proposed
switches (no shaping, patch radius 2, 4000 episodes), 1 %.
"""

from __future__ import annotations

import functools
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uavnav import __version__
from uavnav.config import from_dict, merge, merged_into, parse_overrides, read_yaml, to_dict
from uavnav.errors import ConfigError, MapError, RunFolderError, UavnavError
from uavnav.io import write_json
from uavnav.learn.checkpoint import load_state
from uavnav.learn.config import VARIANTS, LearnerConfig, TrainConfig, variant_learner
from uavnav.learn.dqn import MapBank, neighbours
from uavnav.learn.networks import QParams, q_values
from uavnav.learn.tiebreak import goal_distances, tiebreak_by_distance, tiebreak_with_visits
from uavnav.learn.train import TrainState, make_train, map_bank, policy_params, seed_keys
from uavnav.maps.generate import RandomMapConfig, generate, generate_many
from uavnav.maps.grid import GridMap
from uavnav.mdp import core
from uavnav.mdp.core import MDPConfig
from uavnav.mdp.observations import ObservationConfig, observe
from uavnav.runs import open_run_folder

#: First seed of the held-out maps; training map seeds must stay below it.
HELD_OUT_SEED_BASE = 1_000_000

#: Observation encodings a policy can carry to a map it was not trained on.
GENERALISING_OBSERVATIONS = ("patch",)

OUTCOME_NAMES = ("goal", "obstacle", "timeout")


def _default_train() -> TrainConfig:
    return TrainConfig(
        variant="proposed",
        observation=ObservationConfig(kind="patch"),
        learner=variant_learner("proposed"),
    )


@dataclass(frozen=True)
class GeneralistConfig:
    """One policy trained on a bank of random maps of one shape."""

    maps: RandomMapConfig = field(default_factory=RandomMapConfig)
    """How training maps are drawn (default 20×20×10 at 20 % density, start and goal drawn at
    least half the grid diagonal apart)."""
    train_maps: int = 512
    """Maps in the training bank; each episode draws one uniformly."""
    map_seed_offset: int = 0
    """Training maps use seeds [map_seed_offset, map_seed_offset + train_maps)."""
    train: TrainConfig = field(default_factory=_default_train)
    """Learner, MDP, episodes and seeds; the observation must be "patch"."""

    def __post_init__(self) -> None:
        if self.train_maps < 1:
            raise ConfigError(f"train_maps must be ≥ 1, got {self.train_maps}")
        if self.map_seed_offset < 0:
            raise ConfigError(f"map_seed_offset must be ≥ 0, got {self.map_seed_offset}")
        if self.map_seed_offset + self.train_maps > HELD_OUT_SEED_BASE:
            raise ConfigError(
                f"map_seed_offset + train_maps = {self.map_seed_offset + self.train_maps} must "
                f"be ≤ {HELD_OUT_SEED_BASE:,}: seeds from there on are the held-out maps"
            )
        kind = self.train.observation.kind
        if kind not in GENERALISING_OBSERVATIONS:
            raise ConfigError(
                f"train.observation.kind must be 'patch' for a generalist, got {kind!r}: "
                f"{kind!r} encodes where the agent is on one map (it cannot carry over to "
                "unseen maps); set train.observation.kind=patch"
            )

    @property
    def map_seeds(self) -> range:
        """Seeds of the training maps."""
        return range(self.map_seed_offset, self.map_seed_offset + self.train_maps)


def generalist_config(
    path: str | Path | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    **fields: Any,
) -> GeneralistConfig:
    """Defaults ← the variant's switches ← YAML file ← ``key=value`` overrides ← ``fields``.

    As with :func:`~uavnav.learn.config.train_config`, ``train.variant`` picks the preset whose
    switches fill ``train.learner``, and explicit ``train.learner.*`` values win over it.
    """
    data: dict[str, Any] = read_yaml(path) if path is not None else {}
    data = merge(data, parse_overrides(list(overrides)))
    data = merge(data, fields)
    train = data.get("train", {})
    if not isinstance(train, dict):
        raise ConfigError(f"train must be a mapping of TrainConfig fields, got {train!r}")
    variant = train.get("variant", "proposed")
    if variant not in VARIANTS:
        raise ConfigError(f"unknown variant {variant!r}; available: {sorted(VARIANTS)}")
    base = {
        "train_maps": 2048,
        "train": {
            "variant": variant,
            "episodes": 12000,
            "checkpoint_every": 2000,
            "observation": {"kind": "patch", "patch_radius": 1},
            "learner": {**GENERALIST_LEARNER, **VARIANTS[variant]},
        },
    }
    return from_dict(GeneralistConfig, merge(base, data))


#: Learner values of the generalist that differ from the one-map defaults (assumed; chosen by
#: measurement, see the module docstring): shaping towards the goal, a wider network, updates
#: every second step, slower ε decay for the longer run.
GENERALIST_LEARNER: dict[str, Any] = {
    "reward_shaping": True,
    "shaping_scale": 2.0,
    "train_every": 2,
    "hidden": [128, 128],
    "learning_rate": 2e-4,
    "epsilon_decay": 0.0005,
    "learning_starts": 1000,
    # The generalist's held-out numbers (README) were measured at δ = 20, where the rule decides
    # nearly every move; the one-map default is 1. Kept here until the generalist is revisited.
    "tiebreak_delta": 20.0,
}


# -- training ---------------------------------------------------------------------------------


def _observation_record(obs: ObservationConfig, shape: tuple[int, int, int]) -> dict[str, Any]:
    return {**to_dict(obs), "size": obs.size(shape)}


def train_generalist(
    config: GeneralistConfig,
    out_dir: str | Path,
    *,
    force: bool = False,
    resume: bool = False,
    progress: bool = True,
    stop_after: int | None = None,
) -> Path:
    """Train ``config`` on its bank of random maps; write the run folder and return it.

    Files: ``config.yaml``, ``manifest.json`` (``"kind": "generalist"``, the observation
    encoding, versions), ``checkpoints/state.npz`` + ``progress.json``, ``metrics.csv`` (the
    columns of ``uavnav train``) and ``tb/``. ``stop_after`` ends early with a checkpoint, as a
    crash would (for resume tests).
    """
    from uavnav.learn.experiment import (
        metrics_rows,
        run_chunks,
        write_metrics_csv,
        write_tensorboard,
    )
    from uavnav.learn.memory import check_training_memory, network_input_size

    out = Path(out_dir)
    tcfg = config.train
    shape = config.maps.shape
    check_training_memory(  # before the folder is opened or any map generated
        tcfg,
        network_input_size(tcfg, shape),
        n_maps=config.train_maps,
        grid_shape=shape,
        prefix="train.",
    )
    extra = {
        "variant": tcfg.variant,
        "seeds": list(tcfg.seeds),
        "observation": _observation_record(tcfg.observation, config.maps.shape),
        "train_map_seeds": [config.map_seeds.start, config.map_seeds.stop],
        "held_out_seed_base": HELD_OUT_SEED_BASE,
    }
    resumed = open_run_folder(
        out, to_dict(config), kind="generalist", force=force, resume=resume, extra=extra
    )
    grids = generate_many(config.maps, config.map_seeds)
    trainer = make_train(tcfg, map_bank(grids))
    state, _, _ = run_chunks(
        trainer,
        out / "checkpoints" / "state.npz",
        resume=resumed,
        progress=progress,
        stop_after=stop_after,
        label="generalist",
    )
    rows = metrics_rows(tcfg, state)
    write_metrics_csv(out / "metrics.csv", rows)
    write_tensorboard(out / "tb", rows)
    return out


# -- loading a trained policy -----------------------------------------------------------------


@dataclass(frozen=True)
class Policy:
    """The networks of a finished run folder, ready to act on other maps."""

    label: str
    """Name in tables and figures."""
    run_dir: Path
    kind: str
    """"generalist" or "train" (a one-map run)."""
    config: TrainConfig
    params: QParams
    """Stacked over the run's seeds (leading axis S)."""
    train_shape: tuple[int, int, int]
    """Shape of the maps it was trained on."""


def _read_json_file(path: Path, what: str) -> Any:
    """JSON of a run-folder file; unreadable or corrupt → RunFolderError naming it."""
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunFolderError(f"{path} is not valid JSON ({what}): {exc}") from exc


def _read_run_config(path: Path, cls: type[Any]) -> Any:
    """A run folder's ``config.yaml`` as ``cls``; unreadable, corrupt or invalid → RunFolderError
    naming the file."""
    try:
        return from_dict(cls, read_yaml(path))
    except (UnicodeDecodeError, OSError) as exc:
        raise RunFolderError(f"{path} cannot be read as YAML: {exc}") from exc
    except ConfigError as exc:
        text = str(exc)
        raise RunFolderError(text if str(path) in text else f"{path}: {text}") from exc


def _episodes_done(run: Path) -> int | None:
    """Episodes every seed has finished, as ``checkpoints/progress.json`` records (None: no
    readable record)."""
    path = run / "checkpoints" / "progress.json"
    if not path.is_file():
        return None
    try:
        done = json.loads(path.read_text()).get("episodes_done")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError):
        return None
    return done if isinstance(done, int) else None


#: The file each kind of run writes last, after its final checkpoint: its presence marks a run
#: trained to the end (a killed run resumes with the command beside it).
FINISHED_MARKERS: dict[str, tuple[str, str]] = {
    "train": ("eval.json", "uavnav train MAP --out {run} --resume"),
    "generalist": ("metrics.csv", "uavnav train-generalist --out {run} --resume"),
}


def _unfinished(run: Path, kind: str, done: int | None, episodes: int, why: str) -> RunFolderError:
    command = FINISHED_MARKERS[kind][1]
    trained = (
        "no episode checkpointed yet"
        if done is None
        else f"{min(done, episodes)} of {episodes} episodes trained"
    )
    return RunFolderError(
        f"{run} is an unfinished `uavnav {'train' if kind == 'train' else 'train-generalist'}` "
        f"run ({trained}; {why}): `{command.format(run=run)}` with the options it was started "
        "with finishes it"
    )


def require_finished(run: str | Path, kind: str, episodes: int) -> None:
    """Refuse (RunFolderError) a ``train`` or ``generalist`` run folder whose training did not
    finish: its last file (:data:`FINISHED_MARKERS`) is absent, or its progress record counts
    fewer than ``episodes`` episodes."""
    run = Path(run)
    marker, _ = FINISHED_MARKERS[kind]
    done = _episodes_done(run)
    if not (run / marker).is_file():
        raise _unfinished(run, kind, done, episodes, f"it has no {marker}")
    if done is not None and done < episodes:
        raise _unfinished(run, kind, done, episodes, "checkpoints/progress.json")


def _read_manifest(run_dir: Path) -> dict[str, Any]:
    path = run_dir / "manifest.json"
    if not path.is_file():
        raise RunFolderError(f"{run_dir} is not a run folder: it has no manifest.json")
    manifest = _read_json_file(path, "the run's manifest")
    if not isinstance(manifest, dict):
        raise RunFolderError(f"{path} must hold a JSON object (the run's manifest)")
    written = manifest.get("versions", {}).get("uavnav")
    if written != __version__:
        raise RunFolderError(
            f"{run_dir} was written by uavnav {written}, this is {__version__}: its checkpoint "
            "may not mean the same thing; evaluate it with that version or retrain"
        )
    return manifest


def _encoding_of(size: int, shape: tuple[int, int, int]) -> str:
    """Name the observation encoding an input layer of ``size`` most likely had."""
    if size == 3:
        return "coords"
    if size == math.prod(shape):
        return "onehot"
    side = round((size - 3) ** (1 / 3))
    if side**3 + 3 == size and side % 2 == 1:
        return f"patch (radius {side // 2})"
    return "unknown"


def _check_checkpoint_encoding(
    ckpt: Path, obs: ObservationConfig, shape: tuple[int, int, int]
) -> None:
    """Refuse a checkpoint whose first layer does not take this config's observation."""
    if not ckpt.is_file():
        raise RunFolderError(f"checkpoint {ckpt} does not exist; has the run finished?")
    try:
        with np.load(ckpt) as data:
            first = data["leaf_0000"] if "leaf_0000" in data.files else None
    except Exception as exc:  # numpy raises several types for a corrupt archive
        raise RunFolderError(f"checkpoint {ckpt} is not a readable .npz archive: {exc}") from exc
    if first is None or first.ndim != 3:
        raise RunFolderError(f"checkpoint {ckpt} is not a uavnav training state")
    got = int(first.shape[1])
    want = obs.size(shape)
    if got != want:
        raise RunFolderError(
            f"checkpoint {ckpt} takes observations of size {got} ({_encoding_of(got, shape)}), "
            f"but the run's config says observation.kind={obs.kind!r} (size {want}); the "
            "checkpoint comes from another encoding"
        )


def load_policy(run_dir: str | Path, label: str | None = None) -> Policy:
    """The trained networks of a ``train-generalist`` or ``train`` run folder.

    Refuses (RunFolderError) a folder of another uavnav version, a run whose training did not
    finish (:func:`require_finished`, then the checkpoint's own episode counters: a killed run
    says how far it got and that ``--resume`` finishes it), a corrupt manifest, config or
    checkpoint, a checkpoint whose observation encoding differs from the folder's config or
    manifest, and a checkpoint of another shape.
    """
    run = Path(run_dir)
    manifest = _read_manifest(run)
    kind = manifest.get("kind")
    config_path = run / "config.yaml"
    if kind == "generalist":
        gcfg = _read_run_config(config_path, GeneralistConfig)
        tcfg, shape = gcfg.train, gcfg.maps.shape
        recorded = manifest.get("observation", {})
        mine = _observation_record(tcfg.observation, shape)
        if {k: recorded.get(k) for k in mine} != mine:
            raise RunFolderError(
                f"{run}: manifest.json records observation {recorded}, config.yaml says {mine}"
            )
        grids = [generate(gcfg.maps, s) for s in gcfg.map_seeds[:1]]
    elif kind == "train":
        tcfg = _read_run_config(config_path, TrainConfig)
        try:
            grids = [GridMap.load(run / "map.npz")]
        except MapError as exc:
            raise RunFolderError(f"{run}: {exc}") from exc
        shape = grids[0].shape
    else:
        raise RunFolderError(
            f"{run} holds a {kind!r} run; expected a 'generalist' or 'train' run folder"
        )
    require_finished(run, kind, tcfg.episodes)
    ckpt = run / "checkpoints" / "state.npz"
    _check_checkpoint_encoding(ckpt, tcfg.observation, shape)
    like: TrainState = make_train(tcfg, map_bank(grids)).init(seed_keys(tcfg.seeds))
    state = load_state(ckpt, like)
    done = int(np.min(np.asarray(state.episode)))
    if done < tcfg.episodes:  # the checkpoint itself is the final word
        raise _unfinished(run, kind, done, tcfg.episodes, f"its checkpoint {ckpt.name} says so")
    return Policy(
        label=label or (tcfg.variant if kind == "generalist" else f"{tcfg.variant} (one map)"),
        run_dir=run,
        kind=str(kind),
        config=tcfg,
        params=policy_params(state),
        train_shape=shape,
    )


# -- held-out maps ----------------------------------------------------------------------------


def _split_top_level(text: str) -> list[str]:
    """Split ``a=[1,2],b=3`` at the commas outside brackets."""
    items, depth, current = [], 0, ""
    for ch in text:
        depth += ch in "[({"
        depth -= ch in "])}"
        if ch == "," and depth == 0:
            items.append(current)
            current = ""
        else:
            current += ch
    items.append(current)
    return [i.strip() for i in items if i.strip()]


def parse_map_spec(spec: str | None, base: RandomMapConfig | None = None) -> RandomMapConfig:
    """A held-out map distribution from a RandomMapConfig YAML file or ``key=value,…`` overrides.

    Overrides apply to ``base`` (by default the stock RandomMapConfig). A YAML map spec with
    ``source: random`` is accepted too; its ``seed`` and ``name`` are ignored (held-out maps
    take their own seeds).
    """
    base = base or RandomMapConfig()
    if spec is None or not spec.strip():
        return base
    path = Path(spec)
    if path.suffix.lower() in (".yaml", ".yml"):
        data = read_yaml(path)
        if data.get("source", "random") != "random":
            raise MapError(
                f"map spec {path}: held-out maps must be random (source: random), got "
                f"source {data.get('source')!r}"
            )
        data = {k: v for k, v in data.items() if k not in ("source", "seed", "name")}
        where = f"map spec {path}"
    else:
        if "=" not in spec:
            raise MapError(
                f"--maps {spec!r} must be a RandomMapConfig YAML file or key=value overrides "
                "such as shape=[20,20,10],density=0.2"
            )
        data = parse_overrides(_split_top_level(spec))
        where = f"--maps {spec!r}"
    try:
        return merged_into(base, data)
    except UavnavError as exc:
        raise type(exc)(f"{where}: {exc}") from None


def held_out_maps(
    cfg: RandomMapConfig, count: int, seed_base: int = HELD_OUT_SEED_BASE
) -> list[GridMap]:
    """``count`` maps of seeds ``seed_base …``, each with a reachable goal, or a MapError."""
    if count < 1:
        raise ConfigError(f"count must be ≥ 1, got {count}")
    if seed_base < HELD_OUT_SEED_BASE:
        raise ConfigError(
            f"held-out seeds must start at ≥ {HELD_OUT_SEED_BASE:,} (training maps lie below), "
            f"got {seed_base}"
        )
    grids = []
    for seed in range(seed_base, seed_base + count):
        try:
            grid = generate(cfg, seed)
            grid.require_reachable()
        except MapError as exc:
            raise MapError(
                f"held-out map spec cannot produce a solvable map (seed {seed}): {exc}"
            ) from None
        grids.append(grid)
    return grids


# -- vectorised greedy rollouts ---------------------------------------------------------------


class RolloutBatch:
    """Greedy episodes of S networks on M maps: arrays of shape (S, M) (paths (S, M, T+1, 3))."""

    def __init__(
        self,
        outcome: np.ndarray,
        steps: np.ndarray,
        paths: np.ndarray,
        rule_agreements: np.ndarray,
    ) -> None:
        self.outcome = outcome
        """int: 0 goal, 1 obstacle, 2 timeout (index into OUTCOME_NAMES)."""
        self.steps = steps
        """int: moves made until termination, or max_steps."""
        self.paths = paths
        """int: visited cells from the start; after the end the last cell repeats."""
        self.rule_agreements = rule_agreements
        """int: moves whose action is the one the rule alone (:func:`rule_action`, same visit
        memory) picks in that state; equal to ``steps`` when the learned Q never decided."""


def _tiebreak(
    q: jax.Array,
    valid: jax.Array,
    distance: jax.Array,
    visits: jax.Array | None,
    delta: float | jax.Array,
) -> jax.Array:
    """The paper's tie-break, ranked by visits first when ``visits`` is given."""
    if visits is None:
        return tiebreak_by_distance(q, valid, distance, delta)
    return tiebreak_with_visits(q, valid, distance, visits, delta)


def rule_action(valid: jax.Array, distance: jax.Array, visits: jax.Array | None) -> jax.Array:
    """The tie-break with δ = ∞, i.e. no learning: the valid neighbour nearest the goal (fewest
    visits first when ``visits`` is given); action 0 when no neighbour is valid."""
    return _tiebreak(jnp.zeros(6, jnp.float32), valid, distance, visits, jnp.inf)


def _check_delta(delta: float | None) -> None:
    if delta is not None and not (delta >= 0):  # also refuses NaN
        raise ConfigError(f"delta (the tie-break's δ) must be ≥ 0 or inf, got {delta}")


class _Carry(NamedTuple):
    """What the rollout scan carries through one episode."""

    state: core.EnvState
    done: jax.Array
    outcome: jax.Array
    steps: jax.Array
    agreements: jax.Array
    visits: jax.Array
    """int32 (R, C, A) visit counts of this episode ((1, 1, 1) and unused without memory)."""


@functools.lru_cache(maxsize=16)
def _compiled_rollouts(
    learner: LearnerConfig | None,
    observation: ObservationConfig,
    mdp: MDPConfig,
    visit_memory: bool,
) -> Callable[[Any, MapBank, jax.Array], tuple[jax.Array, ...]]:
    """``run(params, bank, delta)``: one compiled scan of ``mdp.max_steps`` steps under vmap
    over params (leading axis) and maps. ``learner`` None: the rule alone (no network).
    Cached, so evaluating several policies or runs with one config compiles once."""

    def choose(
        q: jax.Array,
        valid: jax.Array,
        distance: jax.Array,
        visits: jax.Array | None,
        delta: jax.Array,
    ) -> jax.Array:
        # The rule alone (learner None) is the tie-break on zero Q-values with δ = ∞.
        if learner is not None and not learner.tiebreak:
            return jnp.argmax(q).astype(jnp.int32)
        return _tiebreak(q, valid, distance, visits, delta)

    def one(p: Any, bank: MapBank, m: jax.Array, delta: jax.Array) -> tuple[jax.Array, ...]:
        envp = core.EnvParams(bank.occupancy[m], bank.start[m], bank.goal[m])
        grid_shape = bank.occupancy.shape[1:]

        def body(c: _Carry, _: None) -> tuple[_Carry, jax.Array]:
            cells, valid = neighbours(bank, m, c.state.position)
            distance = goal_distances(cells, bank.goal[m])
            visits = None
            if visit_memory:
                seen = jnp.clip(cells, 0, jnp.asarray(grid_shape) - 1)
                visits = c.visits[seen[:, 0], seen[:, 1], seen[:, 2]]
            if learner is None:
                q = jnp.zeros(6, jnp.float32)
            else:
                obs = observe(envp, c.state.position, observation)
                q = q_values(p, obs, learner.input_octaves)
            action = choose(q, valid, distance, visits, delta)
            agrees = action == rule_action(valid, distance, visits)
            res = core.step(envp, c.state, action, mdp)
            live = ~c.done
            new_state = jax.tree.map(lambda a, b: jnp.where(live, a, b), res.state, c.state)
            pos = new_state.position
            visits_after = c.visits
            if visit_memory:
                visits_after = c.visits.at[pos[0], pos[1], pos[2]].add(live.astype(jnp.int32))
            carry = _Carry(
                state=new_state,
                done=c.done | res.terminated,
                outcome=jnp.where(
                    live & res.terminated,
                    jnp.where(res.outcome == core.OUTCOME_GOAL, 0, 1),
                    c.outcome,
                ),
                steps=c.steps + live.astype(jnp.int32),
                agreements=c.agreements + (live & agrees).astype(jnp.int32),
                visits=visits_after,
            )
            return carry, pos

        start = envp.start.astype(jnp.int32)
        visits0 = jnp.zeros(grid_shape if visit_memory else (1, 1, 1), jnp.int32)
        if visit_memory:
            visits0 = visits0.at[start[0], start[1], start[2]].set(1)
        init = _Carry(
            core.reset(envp), jnp.bool_(False), jnp.int32(2), jnp.int32(0), jnp.int32(0), visits0
        )
        last, positions = jax.lax.scan(body, init, None, mdp.max_steps)
        path = jnp.concatenate([start[None], positions], axis=0)
        return last.outcome, last.steps, path, last.agreements

    def run(params: Any, bank: MapBank, delta: jax.Array) -> tuple[jax.Array, ...]:
        maps = jnp.arange(bank.occupancy.shape[0])
        return jax.vmap(lambda p: jax.vmap(lambda m: one(p, bank, m, delta))(maps))(params)

    return jax.jit(run)


def _rollouts(
    learner: LearnerConfig | None,
    observation: ObservationConfig,
    mdp: MDPConfig,
    params: Any,
    bank: MapBank,
    delta: float,
    visit_memory: bool,
) -> RolloutBatch:
    run = _compiled_rollouts(learner, observation, mdp, visit_memory)
    result = jax.device_get(run(params, bank, jnp.float32(delta)))
    outcome, steps, paths, agreements = (np.asarray(x) for x in result)
    return RolloutBatch(outcome, steps, paths, agreements)


def greedy_rollouts(
    params: QParams,
    bank: MapBank,
    config: TrainConfig,
    *,
    visit_memory: bool = False,
    delta: float | None = None,
) -> RolloutBatch:
    """Every seed's greedy episode on every map of ``bank``, in one compiled scan.

    Same rules as :func:`uavnav.learn.evaluate.greedy_rollout` (tie-break where the learner uses
    it; an episode ends at the goal, at an obstacle when that terminates, or after max_steps).

    ``delta`` replaces the learner's tie-break δ (``inf``: the rule alone decides among the valid
    actions). ``visit_memory`` ranks the tie-break's candidates by
    :func:`~uavnav.learn.tiebreak.tiebreak_with_visits`: each episode counts the visits of every
    cell, the start once at reset, then the cell the agent is in after each move, so a move that
    leaves it in place (off the grid with ``out_of_grid="stay"``, or into an obstacle that does
    not terminate) counts its cell again. (Such a move only happens as the tie-break's argmax
    fallback, which then repeats until max_steps, so those counts never change a decision.)
    The memory acts only where the tie-break does: a learner without it (``learner.tiebreak``
    false) takes the argmax either way.
    """
    _check_delta(delta)
    lcfg = config.learner
    d = lcfg.tiebreak_delta if delta is None else delta
    memory = visit_memory and lcfg.tiebreak
    return _rollouts(lcfg, config.observation, config.mdp, params, bank, d, memory)


def rule_rollouts(bank: MapBank, mdp: MDPConfig, *, visit_memory: bool = False) -> RolloutBatch:
    """The reference that involves no learning: :func:`rule_action` at every step, on every map
    (arrays of shape (1, M)); ``visit_memory`` as in :func:`greedy_rollouts`."""
    dummy = jnp.zeros(1)  # one "seed", no network
    return _rollouts(None, ObservationConfig(), mdp, dummy, bank, math.inf, visit_memory)


# -- evaluation -------------------------------------------------------------------------------

#: Label suffix of a row evaluated with the per-episode visit memory.
MEMORY_SUFFIX = " + visit memory"

#: Label of the reference rows that involve no learning (δ = ∞: nearest valid neighbour).
RULE_LABEL = "rule only"


def summarize(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Rates of each outcome, the distribution of steps / A* steps over successful episodes and,
    when the records count them, the share of moves the rule alone would also have made."""
    n = len(records)
    ratios = np.array([r["ratio"] for r in records if r["outcome"] == "goal"], dtype=float)
    out: dict[str, Any] = {"episodes": n}
    for name, key in (("goal", "success_rate"), ("obstacle", "collision_rate")):
        out[key] = sum(r["outcome"] == name for r in records) / n
    out["timeout_rate"] = sum(r["outcome"] == "timeout" for r in records) / n
    if ratios.size:
        edges = [1.0, 1.05, 1.1, 1.25, 1.5, 2.0, math.inf]
        counts, _ = np.histogram(ratios, bins=edges)
        out["ratio"] = {
            "mean": float(ratios.mean()),
            "median": float(np.median(ratios)),
            "p90": float(np.quantile(ratios, 0.9)),
            "max": float(ratios.max()),
            "optimal_fraction": float(np.mean(ratios == 1.0)),
            "histogram": {
                "edges": [e if math.isfinite(e) else None for e in edges],
                "counts": counts.tolist(),
            },
        }
    else:
        out["ratio"] = None
    if records and all("rule_agreements" in r for r in records):
        moves = sum(r["steps"] for r in records)
        out["rule_agreement"] = sum(r["rule_agreements"] for r in records) / moves
    return out


def _records(
    batch: RolloutBatch, train_seeds: list[int | None], seeds: list[int], astar_steps: list[int]
) -> list[dict[str, Any]]:
    records = []
    for s, seed in enumerate(train_seeds):
        for m, map_seed in enumerate(seeds):
            outcome = OUTCOME_NAMES[int(batch.outcome[s, m])]
            steps = int(batch.steps[s, m])
            records.append(
                {
                    "map_seed": map_seed,
                    "seed": seed,
                    "outcome": outcome,
                    "steps": steps,
                    "astar_steps": astar_steps[m],
                    "ratio": steps / astar_steps[m] if outcome == "goal" else None,
                    "rule_agreements": int(batch.rule_agreements[s, m]),
                }
            )
    return records


def _check_encodable(policy: Policy, grids: list[GridMap]) -> None:
    if policy.config.observation.kind == "onehot" and grids[0].shape != policy.train_shape:
        raise MapError(
            f"{policy.run_dir} uses onehot observations of a {policy.train_shape} grid; "
            f"held-out maps of shape {grids[0].shape} cannot be encoded"
        )


def _delta_record(delta: float) -> float | None:
    """δ as JSON: a number, or null for ∞."""
    return float(delta) if math.isfinite(delta) else None


def _policy_rows(
    policy: Policy,
    bank: MapBank,
    seeds: list[int],
    astar_steps: list[int],
    delta: float | None,
) -> list[dict[str, Any]]:
    """The policy's row and, when it uses the tie-break, its row with the visit memory."""
    lcfg = policy.config.learner
    d = lcfg.tiebreak_delta if delta is None else delta
    label = policy.label if delta is None or not lcfg.tiebreak else f"{policy.label} (δ {d:g})"
    rows = []
    for memory in (False, True) if lcfg.tiebreak else (False,):
        batch = greedy_rollouts(policy.params, bank, policy.config, visit_memory=memory, delta=d)
        records = _records(batch, list(policy.config.seeds), seeds, astar_steps)
        rows.append(
            {
                "label": label + (MEMORY_SUFFIX if memory else ""),
                "decides": "network",
                "run": str(policy.run_dir),
                "kind": policy.kind,
                "variant": policy.config.variant,
                "observation": to_dict(policy.config.observation),
                "seeds": list(policy.config.seeds),
                "tiebreak": lcfg.tiebreak,
                "tiebreak_delta": _delta_record(d) if lcfg.tiebreak else None,
                "visit_memory": memory,
                "summary": summarize(records),
                "episodes": records,
            }
        )
    return rows


def _rule_rows(
    bank: MapBank, mdp: MDPConfig, seeds: list[int], astar_steps: list[int]
) -> list[dict[str, Any]]:
    """The two rows that involve no learning: the rule alone, without and with the memory."""
    rows = []
    for memory in (False, True):
        batch = rule_rollouts(bank, mdp, visit_memory=memory)
        records = _records(batch, [None], seeds, astar_steps)
        rows.append(
            {
                "label": RULE_LABEL + (MEMORY_SUFFIX if memory else ""),
                "decides": "rule",
                "run": None,
                "tiebreak": True,
                "tiebreak_delta": None,
                "visit_memory": memory,
                "summary": summarize(records),
                "episodes": records,
            }
        )
    return rows


def evaluate_checkpoint(
    run_dir: str | Path,
    map_spec: str | RandomMapConfig | None,
    count: int,
    *,
    baseline: str | Path | None = None,
    seed_base: int = HELD_OUT_SEED_BASE,
    delta: float | None = None,
) -> dict[str, Any]:
    """Greedy success and path length of a run's policy on ``count`` maps it never saw.

    ``map_spec``: a RandomMapConfig YAML or ``key=value,…`` overrides of the run's training map
    config (None: the training distribution itself, on held-out seeds). Rows (``policies``):
    A* (ratio 1 by definition); the run's policy, plain and (when it uses the tie-break) with
    the per-episode visit memory; the same for ``baseline``, another run's policy on the same
    maps; and the two references without learning, the rule alone (δ = ∞) without and with the
    memory. ``delta`` overrides every tie-break learner's δ (``inf``: only the rule decides),
    to show how much the learned Q decides.
    """
    from uavnav.plan.astar import astar

    _check_delta(delta)
    run = Path(run_dir)
    manifest = _read_manifest(run)
    train_maps = RandomMapConfig()
    if manifest.get("kind") == "generalist":
        train_maps = _read_run_config(run / "config.yaml", GeneralistConfig).maps
    maps_cfg = (
        map_spec if isinstance(map_spec, RandomMapConfig) else parse_map_spec(map_spec, train_maps)
    )
    policies = [load_policy(run)]  # before the maps: an unfinished run is refused at once
    if baseline is not None:
        policies.append(load_policy(baseline))
    grids = held_out_maps(maps_cfg, count, seed_base)
    for policy in policies:
        _check_encodable(policy, grids)
    seeds = list(range(seed_base, seed_base + count))
    astar_steps = [astar(g).steps for g in grids]
    bank = map_bank(grids)
    start = time.perf_counter()
    table = [
        {
            "label": "astar",
            "decides": "planner",
            "run": None,
            "summary": summarize(
                [
                    {"outcome": "goal", "ratio": 1.0, "steps": a, "astar_steps": a}
                    for a in astar_steps
                ]
            ),
        }
    ]
    for policy in policies:
        table += _policy_rows(policy, bank, seeds, astar_steps, delta)
    table += _rule_rows(bank, policies[0].config.mdp, seeds, astar_steps)
    return {
        "run": str(run),
        "maps": {
            "config": to_dict(maps_cfg),
            "count": count,
            "seeds": [seed_base, seed_base + count],
            "astar_steps": astar_steps,
        },
        "delta": None if delta is None else _delta_record(delta),
        "delta_overridden": delta is not None,
        "policies": table,
        "seconds": round(time.perf_counter() - start, 3),
    }


def _row_style(row: dict[str, Any]) -> dict[str, Any]:
    """Colour by what decides (the learner's colour, or black for the rule); dashed with memory."""
    from uavnav.report.style import learner_color

    colour = learner_color(row["variant"]) if row["decides"] == "network" else "#444444"
    return {"color": colour, "linestyle": "--" if row.get("visit_memory") else "-"}


def write_evaluation(result: dict[str, Any], out: str | Path) -> tuple[Path, Path]:
    """Write the JSON and, beside it (same stem, ``.png``), the ratio histogram and outcomes."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from uavnav.io import atomic_path
    from uavnav.report.style import DPI

    out = Path(out)
    write_json(out, result)
    rows = [p for p in result["policies"] if p["label"] != "astar"]
    fig, (ax_ratio, ax_out) = plt.subplots(1, 2, figsize=(13, 5))
    ratios_of = {
        p["label"]: [e["ratio"] for e in p["episodes"] if e["ratio"] is not None] for p in rows
    }
    top = max([2.0] + [max(r) for r in ratios_of.values() if r])
    bins = np.linspace(1.0, top, 21)
    for p in rows:
        if ratios_of[p["label"]]:
            ratios = ratios_of[p["label"]]
            ax_ratio.hist(  # as a share of all the row's episodes: rows differ in seeds
                ratios,
                bins=bins,
                weights=np.full(len(ratios), 1.0 / len(p["episodes"])),
                histtype="step",
                linewidth=1.8,
                label=p["label"],
                **_row_style(p),
            )
    ax_ratio.axvline(1.0, color="black", linestyle=":", label="A*")
    ax_ratio.set_xlabel("greedy steps / A* steps (successful episodes)")
    ax_ratio.set_ylabel("fraction of the row's episodes")
    ax_ratio.legend(fontsize="small")
    labels = [p["label"] for p in result["policies"]]
    bottom = np.zeros(len(labels))
    for name, key, colour in (
        ("goal", "success_rate", "#2ca02c"),
        ("obstacle", "collision_rate", "#d62728"),
        ("timeout", "timeout_rate", "#7f7f7f"),
    ):
        values = np.array([p["summary"][key] for p in result["policies"]])
        ax_out.bar(labels, values, bottom=bottom, color=colour, label=name)
        bottom += values
    for i, p in enumerate(result["policies"]):
        agree = p["summary"].get("rule_agreement")
        if agree is not None and p["decides"] == "network":
            ax_out.text(
                i, 0.02, f"moves as rule\n{100 * agree:.1f} %", ha="center", fontsize="x-small"
            )
    ax_out.set_ylim(0, 1)
    ax_out.set_ylabel(f"fraction of {result['maps']['count']} held-out maps × seeds")
    ax_out.tick_params(axis="x", labelrotation=30, labelsize="small")
    for tick in ax_out.get_xticklabels():
        tick.set_horizontalalignment("right")
    ax_out.legend(fontsize="small")
    fig.tight_layout()
    png = out.with_suffix(".png")
    with atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=DPI)
    plt.close(fig)
    return out, png
