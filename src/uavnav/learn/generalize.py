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
``lax.scan`` of ``max_steps`` steps under ``vmap`` over seeds and maps.

Measured (2-core CPU shared with another run, one seed, maps 20×20×10 at 20 %, greedy policy on
100 held-out maps):

- the defaults of :func:`generalist_config` (proposed switches plus GENERALIST_LEARNER, patch
  radius 1, 2048 training maps, 12 000 episodes; 202 s, 324 k steps): success 85 %, collisions
  0 %, timeouts 15 %; over the successes steps / A* mean 1.009, median 1.0, max 1.10;
- the same with 512 maps and learning rate 5e-4: success 83 %;
- 3000 episodes, 512 maps, learning rate 5e-4, ε decay 0.002: success 84 %;
- the plain proposed switches (no shaping, patch radius 2, 4000 episodes): success 1 %
  (98 % timeouts).

Every failure was a timeout: the memoryless greedy policy cycles in a dead end. The issue's goal
(≥ 90 % success) is not reached yet.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from uavnav import __version__
from uavnav.config import from_dict, merge, merged_into, parse_overrides, read_yaml, to_dict
from uavnav.errors import ConfigError, MapError, RunFolderError, UavnavError
from uavnav.io import write_json
from uavnav.learn.checkpoint import load_state
from uavnav.learn.config import VARIANTS, TrainConfig, variant_learner
from uavnav.learn.dqn import MapBank, greedy_action
from uavnav.learn.networks import QParams, apply_mlp
from uavnav.learn.train import TrainState, make_train, map_bank, seed_keys
from uavnav.maps.generate import RandomMapConfig, generate, generate_many
from uavnav.maps.grid import GridMap
from uavnav.mdp import core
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

    out = Path(out_dir)
    tcfg = config.train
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


def _read_manifest(run_dir: Path) -> dict[str, Any]:
    path = run_dir / "manifest.json"
    if not path.is_file():
        raise RunFolderError(f"{run_dir} is not a run folder: it has no manifest.json")
    manifest = json.loads(path.read_text())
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
    with np.load(ckpt) as data:
        if "leaf_0000" not in data.files or data["leaf_0000"].ndim != 3:
            raise RunFolderError(f"checkpoint {ckpt} is not a uavnav training state")
        got = int(data["leaf_0000"].shape[1])
    want = obs.size(shape)
    if got != want:
        raise RunFolderError(
            f"checkpoint {ckpt} takes observations of size {got} ({_encoding_of(got, shape)}), "
            f"but the run's config says observation.kind={obs.kind!r} (size {want}); the "
            "checkpoint comes from another encoding"
        )


def load_policy(run_dir: str | Path, label: str | None = None) -> Policy:
    """The trained networks of a ``train-generalist`` or ``train`` run folder.

    Refuses (RunFolderError) a folder of another uavnav version, a checkpoint whose observation
    encoding differs from the folder's config or manifest, and a checkpoint of another shape.
    """
    run = Path(run_dir)
    manifest = _read_manifest(run)
    kind = manifest.get("kind")
    config_path = run / "config.yaml"
    if kind == "generalist":
        gcfg = from_dict(GeneralistConfig, read_yaml(config_path))
        tcfg, shape = gcfg.train, gcfg.maps.shape
        recorded = manifest.get("observation", {})
        mine = _observation_record(tcfg.observation, shape)
        if {k: recorded.get(k) for k in mine} != mine:
            raise RunFolderError(
                f"{run}: manifest.json records observation {recorded}, config.yaml says {mine}"
            )
        grids = [generate(gcfg.maps, s) for s in gcfg.map_seeds[:1]]
    elif kind == "train":
        tcfg = from_dict(TrainConfig, read_yaml(config_path))
        grids = [GridMap.load(run / "map.npz")]
        shape = grids[0].shape
    else:
        raise RunFolderError(
            f"{run} holds a {kind!r} run; expected a 'generalist' or 'train' run folder"
        )
    ckpt = run / "checkpoints" / "state.npz"
    _check_checkpoint_encoding(ckpt, tcfg.observation, shape)
    like: TrainState = make_train(tcfg, map_bank(grids)).init(seed_keys(tcfg.seeds))
    state = load_state(ckpt, like)
    return Policy(
        label=label or (tcfg.variant if kind == "generalist" else f"{tcfg.variant} (one map)"),
        run_dir=run,
        kind=str(kind),
        config=tcfg,
        params=state.params,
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

    def __init__(self, outcome: np.ndarray, steps: np.ndarray, paths: np.ndarray) -> None:
        self.outcome = outcome
        """int: 0 goal, 1 obstacle, 2 timeout (index into OUTCOME_NAMES)."""
        self.steps = steps
        """int: moves made until termination, or max_steps."""
        self.paths = paths
        """int: visited cells from the start; after the end the last cell repeats."""


def greedy_rollouts(params: QParams, bank: MapBank, config: TrainConfig) -> RolloutBatch:
    """Every seed's greedy episode on every map of ``bank``, in one compiled scan.

    Same rules as :func:`uavnav.learn.evaluate.greedy_rollout` (tie-break where the learner uses
    it; an episode ends at the goal, at an obstacle when that terminates, or after max_steps).
    """
    lcfg, mcfg, ocfg = config.learner, config.mdp, config.observation
    n_maps = bank.occupancy.shape[0]

    def one(p: QParams, m: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
        envp = core.EnvParams(bank.occupancy[m], bank.start[m], bank.goal[m])

        def body(carry: tuple, _: None) -> tuple[tuple, jax.Array]:
            state, done, outcome, steps = carry
            q = apply_mlp(p, observe(envp, state.position, ocfg))
            action = greedy_action(q, bank, m, state.position, lcfg)
            res = core.step(envp, state, action, mcfg)
            ended = ~done & res.terminated
            code = jnp.where(res.outcome == core.OUTCOME_GOAL, 0, 1)
            new_state = jax.tree.map(lambda a, b: jnp.where(done, b, a), res.state, state)
            carry = (
                new_state,
                done | res.terminated,
                jnp.where(ended, code, outcome),
                steps + (~done).astype(jnp.int32),
            )
            return carry, new_state.position

        init = (core.reset(envp), jnp.bool_(False), jnp.int32(2), jnp.int32(0))
        (_, _, outcome, steps), positions = jax.lax.scan(body, init, None, mcfg.max_steps)
        path = jnp.concatenate([envp.start[None].astype(jnp.int32), positions], axis=0)
        return outcome, steps, path

    maps = jnp.arange(n_maps)
    run = jax.jit(jax.vmap(lambda p: jax.vmap(lambda m: one(p, m))(maps)))
    outcome, steps, paths = jax.device_get(run(params))
    return RolloutBatch(np.asarray(outcome), np.asarray(steps), np.asarray(paths))


# -- evaluation -------------------------------------------------------------------------------


def summarize(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Rates of each outcome and the distribution of steps / A* steps over successful episodes."""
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
    return out


def _policy_records(
    policy: Policy, grids: list[GridMap], seeds: list[int], astar_steps: list[int]
) -> list[dict[str, Any]]:
    if policy.config.observation.kind == "onehot" and grids[0].shape != policy.train_shape:
        raise MapError(
            f"{policy.run_dir} uses onehot observations of a {policy.train_shape} grid; "
            f"held-out maps of shape {grids[0].shape} cannot be encoded"
        )
    batch = greedy_rollouts(policy.params, map_bank(grids), policy.config)
    records = []
    for s, seed in enumerate(policy.config.seeds):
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
                }
            )
    return records


def evaluate_checkpoint(
    run_dir: str | Path,
    map_spec: str | RandomMapConfig | None,
    count: int,
    *,
    baseline: str | Path | None = None,
    seed_base: int = HELD_OUT_SEED_BASE,
) -> dict[str, Any]:
    """Greedy success and path length of a run's policy on ``count`` maps it never saw.

    ``map_spec``: a RandomMapConfig YAML or ``key=value,…`` overrides of the run's training map
    config (None: the training distribution itself, on held-out seeds). The table also holds
    A* (ratio 1 by definition) and, with ``baseline``, another run's policy on the same maps.
    """
    from uavnav.plan.astar import astar

    run = Path(run_dir)
    manifest = _read_manifest(run)
    train_maps = RandomMapConfig()
    if manifest.get("kind") == "generalist":
        train_maps = from_dict(GeneralistConfig, read_yaml(run / "config.yaml")).maps
    maps_cfg = (
        map_spec if isinstance(map_spec, RandomMapConfig) else parse_map_spec(map_spec, train_maps)
    )
    grids = held_out_maps(maps_cfg, count, seed_base)
    policies = [load_policy(run)]
    if baseline is not None:
        policies.append(load_policy(baseline))
    seeds = list(range(seed_base, seed_base + count))
    astar_steps = [astar(g).steps for g in grids]
    start = time.perf_counter()
    table = [
        {
            "label": "astar",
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
        records = _policy_records(policy, grids, seeds, astar_steps)
        table.append(
            {
                "label": policy.label,
                "run": str(policy.run_dir),
                "kind": policy.kind,
                "variant": policy.config.variant,
                "observation": to_dict(policy.config.observation),
                "seeds": list(policy.config.seeds),
                "summary": summarize(records),
                "episodes": records,
            }
        )
    return {
        "run": str(run),
        "maps": {
            "config": to_dict(maps_cfg),
            "count": count,
            "seeds": [seed_base, seed_base + count],
            "astar_steps": astar_steps,
        },
        "policies": table,
        "seconds": round(time.perf_counter() - start, 3),
    }


def write_evaluation(result: dict[str, Any], out: str | Path) -> tuple[Path, Path]:
    """Write the JSON and, beside it (same stem, ``.png``), the ratio histogram and outcomes."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from uavnav.report.style import DPI, learner_color

    out = Path(out)
    write_json(out, result)
    learned = [p for p in result["policies"] if p["label"] != "astar"]
    fig, (ax_ratio, ax_out) = plt.subplots(1, 2, figsize=(12, 4.5))
    for p in learned:
        ratios = [e["ratio"] for e in p["episodes"] if e["ratio"] is not None]
        if ratios:
            ax_ratio.hist(
                ratios,
                bins=np.linspace(1.0, max(2.0, max(ratios)), 21),
                alpha=0.6,
                label=p["label"],
                color=learner_color(p["variant"]),
            )
    ax_ratio.axvline(1.0, color="black", linestyle="--", label="A*")
    ax_ratio.set_xlabel("greedy steps / A* steps (successful episodes)")
    ax_ratio.set_ylabel("episodes")
    ax_ratio.legend()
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
    ax_out.set_ylim(0, 1)
    ax_out.set_ylabel(f"fraction of {result['maps']['count']} held-out maps × seeds")
    ax_out.legend()
    fig.tight_layout()
    png = out.with_suffix(".png")
    from uavnav.io import atomic_path

    with atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=DPI)
    plt.close(fig)
    return out, png
