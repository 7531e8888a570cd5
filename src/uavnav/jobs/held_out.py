"""The held-out evaluation (``uavnav evaluate``): a trained policy judged on maps it never saw,
beside A* and the rule alone.

Rows (``policies`` of the result): A* (ratio 1 by definition); each policy plain and, when it
uses the tie-break, with the per-episode visit memory; the two references that involve no
learning, the rule alone (δ = ∞) without and with the memory. The JSON keeps every episode.
Measurements: docs/generalist.md.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import jax
import numpy as np

from uavnav.config.convert import to_dict
from uavnav.errors import ConfigError, MapError
from uavnav.io import write_json
from uavnav.learn.bank import MapBank, map_bank
from uavnav.learn.generalist import GeneralistConfig
from uavnav.learn.policy import Policy, load_policy, read_manifest, read_run_config
from uavnav.learn.rollout import (
    RolloutBatch,
    check_delta,
    greedy_rollouts,
    rule_rollouts,
)
from uavnav.maps.generate import RandomMapConfig
from uavnav.maps.grid import GridMap
from uavnav.maps.held_out import (
    HELD_OUT_SEED_BASE,
    held_out_distribution,
    held_out_maps,
    load_map_files,
    map_files,
)
from uavnav.mdp.core import OUTCOME_NAMES, MDPConfig
from uavnav.plan.astar import astar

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
    batch: RolloutBatch,
    train_seeds: list[int | None],
    maps: list[dict[str, Any]],
    astar_steps: list[int],
) -> list[dict[str, Any]]:
    """One record per (training seed, map); ``maps`` names each map (its seed or its file)."""
    records = []
    for s, seed in enumerate(train_seeds):
        for m, which in enumerate(maps):
            outcome = OUTCOME_NAMES[int(batch.outcome[s, m])]
            steps = int(batch.steps[s, m])
            records.append(
                {
                    **which,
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
    if policy.config.observation.kind in ("onehot", "belief_grid") and (
        grids[0].shape != policy.train_shape
    ):
        raise MapError(
            f"{policy.run_dir} uses {policy.config.observation.kind} observations of a "
            f"{policy.train_shape} grid; "
            f"held-out maps of shape {grids[0].shape} cannot be encoded"
        )


def _delta_record(delta: float) -> float | None:
    """δ as JSON: a number, or null for ∞."""
    return float(delta) if math.isfinite(delta) else None


#: Label suffix of a tie-break policy's rows at δ = 0: the network's argmax alone decides.
NETWORK_ALONE = " (δ 0, network alone)"


def _policy_rows(
    policy: Policy,
    bank: MapBank,
    maps: list[dict[str, Any]],
    astar_steps: list[int],
    delta: float | None,
) -> list[dict[str, Any]]:
    """The policy's rows: plain and, when it uses the tie-break, with the visit memory. A
    tie-break policy is rolled out at its own δ and at δ = 0, where only the network decides
    (a policy whose own δ is 0: at δ 0 and at one step's cost, the paper's small δ)."""
    lcfg = policy.config.learner
    runs: list[tuple[float, str]] = []
    if delta is not None and lcfg.tiebreak:
        runs.append((delta, f"{policy.label} (δ {delta:g})"))
    elif lcfg.tiebreak and lcfg.tiebreak_delta == 0:  # its own rows are the network's alone
        runs.append((0.0, policy.label + NETWORK_ALONE))
        step = abs(policy.config.mdp.step_reward)
        runs.append((step, f"{policy.label} (δ {step:g}, tie-break)"))
    else:
        runs.append((lcfg.tiebreak_delta, policy.label))
        if lcfg.tiebreak:
            runs.append((0.0, policy.label + NETWORK_ALONE))
    rows = []
    for d, label in runs:
        for memory in (False, True) if lcfg.tiebreak else (False,):
            batch = greedy_rollouts(
                policy.params, bank, policy.config, visit_memory=memory, delta=d
            )
            records = _records(batch, list(policy.config.seeds), maps, astar_steps)
            rows.append(
                {
                    "label": label + (MEMORY_SUFFIX if memory else ""),
                    "decides": "network",
                    "run": str(policy.run_dir),
                    "kind": policy.kind,
                    "variant": policy.config.variant,
                    "network": lcfg.network,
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
    bank: MapBank, mdp: MDPConfig, maps: list[dict[str, Any]], astar_steps: list[int]
) -> list[dict[str, Any]]:
    """The two rows that involve no learning: the rule alone, without and with the memory."""
    rows = []
    for memory in (False, True):
        batch = rule_rollouts(bank, mdp, visit_memory=memory)
        records = _records(batch, [None], maps, astar_steps)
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
    map_overrides: list[str] | tuple[str, ...] = (),
    sensor_overrides: list[str] | tuple[str, ...] = (),
) -> dict[str, Any]:
    """Greedy success and path length of a run's policy on maps it never saw.

    A run trained with a sensor is flown through it (:func:`_sensing_evaluation`), its sensor
    and belief model changed by ``sensor_overrides`` (``sensor.KEY=V``, ``belief.KEY=V``).

    ``map_spec``: map files — a folder, a glob, or one file (anything ``load_map`` reads; then
    ``count`` is the number of files) — or a RandomMapConfig YAML over the run's training map
    config (or a RandomMapConfig itself, in its place), with ``map_overrides``
    (``maps.KEY=VALUE``, as ``--set``) on top, of which ``count`` maps on held-out seeds are
    drawn (None and no overrides: the training distribution itself).

    Rows (``policies``): A* (ratio 1 by definition); the run's policy, plain and (when it uses
    the tie-break) with the per-episode visit memory, and both again at δ = 0, the network
    alone; the same for ``baseline``, another run's policy on the same maps; and the two
    references without learning, the rule alone (δ = ∞) without and with the memory.
    ``delta`` overrides every tie-break learner's δ (``inf``: only the rule decides), to show
    how much the learned Q decides.
    """
    check_delta(delta)
    run = Path(run_dir)
    files, maps_cfg = _held_out_source(run, map_spec, map_overrides)
    policies = [load_policy(run)]  # before the maps: an unfinished run is refused at once
    if baseline is not None:
        policies.append(load_policy(baseline))
    grids, names = _held_out_grids(files, maps_cfg, count, seed_base)
    for policy in policies:
        _check_encodable(policy, grids)
    astar_steps = [astar(g).steps for g in grids]
    if _trained_with_a_sensor(run, policies[0], sensor_overrides, delta):
        return _sensing_evaluation(
            run, policies, grids, names, astar_steps, maps_cfg, files, sensor_overrides
        )
    bank = map_bank(grids)
    start = time.perf_counter()
    table = [_astar_row(astar_steps)]
    for policy in policies:
        table += _policy_rows(policy, bank, names, astar_steps, delta)
    table += _rule_rows(bank, policies[0].config.mdp, names, astar_steps)
    maps_record = _maps_record(grids, names, astar_steps, maps_cfg, files)
    return {
        "run": str(run),
        "maps": maps_record,
        "delta": None if delta is None else _delta_record(delta),
        "delta_overridden": delta is not None,
        "policies": table,
        "seconds": round(time.perf_counter() - start, 3),
    }


def _held_out_source(
    run: Path,
    map_spec: str | RandomMapConfig | None,
    map_overrides: list[str] | tuple[str, ...],
) -> tuple[list[Path] | None, RandomMapConfig | None]:
    """Where the held-out maps come from: the map files ``map_spec`` names, or else the random
    map distribution (over the run's training maps, see :func:`evaluate_checkpoint`)."""
    manifest = read_manifest(run)
    train_maps = RandomMapConfig()
    if manifest.get("kind") == "generalist":
        train_maps = read_run_config(run / "config.yaml", GeneralistConfig).maps
    files = map_files(map_spec) if isinstance(map_spec, str) else None
    if files is not None and map_overrides:
        raise ConfigError(
            f"--set {' '.join(map_overrides)}: map files are not random maps; --set maps.KEY=V "
            "applies only to a distribution of random maps"
        )
    maps_cfg = None
    if files is None:  # a RandomMapConfig given stands in for the training maps
        base = map_spec if isinstance(map_spec, RandomMapConfig) else train_maps
        spec = map_spec if isinstance(map_spec, str) else None
        maps_cfg = held_out_distribution(spec, base, map_overrides)
    return files, maps_cfg


def _held_out_grids(
    files: list[Path] | None, maps_cfg: RandomMapConfig | None, count: int, seed_base: int
) -> tuple[list[GridMap], list[dict[str, Any]]]:
    """The held-out maps, and what names each in the result (its file or its seed)."""
    if files is not None:
        return load_map_files(files), [{"map_file": str(f)} for f in files]
    grids = held_out_maps(maps_cfg, count, seed_base)  # type: ignore[arg-type]
    return grids, [{"map_seed": s} for s in range(seed_base, seed_base + count)]


def _trained_with_a_sensor(
    run: Path, policy: Policy, sensor_overrides: list[str] | tuple[str, ...], delta: float | None
) -> bool:
    """Whether the run flies through a sensor; refuses the options that do not apply (sensor
    settings for a run on the whole map, ``--delta`` for one with a sensor)."""
    if policy.config.sensor.kind == "none":
        if sensor_overrides:
            raise ConfigError(
                f"--set {' '.join(sensor_overrides)}: {run} was trained without a sensor, on the "
                "whole map"
            )
        return False
    if delta is not None:
        raise ConfigError(
            f"--delta: {run} was trained with a sensor; its networks fly the maps as "
            "trained (their own δ on the belief)"
        )
    return True


def _astar_row(astar_steps: list[int]) -> dict[str, Any]:
    """A*'s row: every map reached in its own steps (ratio 1 by definition)."""
    return {
        "label": "astar",
        "decides": "planner",
        "run": None,
        "summary": summarize(
            [{"outcome": "goal", "ratio": 1.0, "steps": a, "astar_steps": a} for a in astar_steps]
        ),
    }


def _maps_record(
    grids: list[GridMap],
    names: list[dict[str, Any]],
    astar_steps: list[int],
    maps_cfg: RandomMapConfig | None,
    files: list[Path] | None,
) -> dict[str, Any]:
    """The result's ``maps``: how many, A*'s steps on each, and the files or the distribution
    and seed range they came from."""
    record: dict[str, Any] = {"count": len(grids), "astar_steps": astar_steps}
    if files is not None:
        record["files"] = [str(f) for f in files]
        record["shape"] = list(grids[0].shape)
    else:
        record["config"] = to_dict(maps_cfg)
        record["seeds"] = [names[0]["map_seed"], names[-1]["map_seed"] + 1]
    return record


def _sensing_evaluation(
    run: Path,
    policies: list[Policy],
    grids: list[GridMap],
    names: list[dict[str, Any]],
    astar_steps: list[int],
    maps_cfg: RandomMapConfig | None,
    files: list[Path] | None,
    sensor_overrides: list[str] | tuple[str, ...] = (),
) -> dict[str, Any]:
    """A run trained with a sensor, on maps it never saw AND never given: each seed's network
    and the navigators that do not learn (D* Lite, replanned A*, mdp-planning, the rule, the
    oracle) fly every map once through the run's sensor, with the same noise on a map for every
    row (its noise seed is the map's index); the episodes have ``uavnav navigate``'s fields."""
    from uavnav.config import load_config
    from uavnav.jobs.navigate import NavigateConfig, World
    from uavnav.plan.navigators import REFERENCE_NAMES, reference_navigator

    config = policies[0].config
    for other in policies[1:]:
        if (other.config.sensor, other.config.belief) != (config.sensor, config.belief):
            raise ConfigError(
                f"--baseline {other.run_dir} was trained with another sensor or belief model "
                f"than {run}; compare runs of one sensor"
            )
    trained = {name: to_dict(getattr(config, name)) for name in ("sensor", "belief", "mdp")}
    nav = load_config(NavigateConfig, None, sensor_overrides, base=trained)
    world = World(grids[0], nav)
    start = time.perf_counter()

    def row(label: str, decides: str, make: Any, extra: dict[str, Any]) -> dict[str, Any]:
        return _navigated_row(world, grids, names, astar_steps, label, decides, make, extra)

    table = [r for policy in policies for r in _network_rows(policy, row)]
    for name in REFERENCE_NAMES:
        decides = "oracle" if name == "oracle" else "planner" if name != "rule" else "rule"
        table.append(
            row(name, decides, lambda grid, n=name: reference_navigator(n, grid), {"run": None})
        )
    maps_record = _maps_record(grids, names, astar_steps, maps_cfg, files)
    return {
        "run": str(run),
        "maps": maps_record,
        "sensor": to_dict(nav.sensor),
        "belief": nav.belief.to_json(),
        "trained_sensor": to_dict(config.sensor),
        "delta": None,
        "delta_overridden": False,
        "policies": table,
        "seconds": round(time.perf_counter() - start, 3),
    }


def _navigated_row(
    world: Any,
    grids: list[GridMap],
    names: list[dict[str, Any]],
    astar_steps: list[int],
    label: str,
    decides: str,
    make: Any,
    extra: dict[str, Any],
) -> dict[str, Any]:
    """One row of a sensing evaluation: the navigator ``make(grid)`` flies every map once
    through ``world``'s sensor (map m draws noise seed m), its episodes in navigate's fields."""
    from uavnav.jobs.navigate import episode_summary

    episodes = []
    for m, (grid, which) in enumerate(zip(grids, names, strict=True)):
        episode, _ = world.on(grid).run(make(grid), m, astar_steps[m], None)
        record = episode.to_json()
        record.update(which)
        record["astar_steps"] = astar_steps[m]
        record["ratio"] = record["steps_over_oracle"]
        episodes.append(record)
    return {
        "label": label,
        "decides": decides,
        **extra,
        "summary": {**summarize(episodes), **episode_summary(episodes)},
        "episodes": episodes,
    }


def _network_rows(policy: Policy, row: Any) -> list[dict[str, Any]]:
    """A sensing run's rows of ``policy``: each seed's network flown by ``row``."""
    from uavnav.learn.sensing import LearnedNavigator

    rows = []
    for i, seed in enumerate(policy.config.seeds):
        params = jax.tree.map(lambda x, i=i: x[i], policy.params)
        label = f"{policy.label} (seed {seed})"
        rows.append(
            row(
                label,
                "network",
                lambda grid, p=params, pol=policy, lab=label: LearnedNavigator(p, pol.config, lab),
                {
                    "run": str(policy.run_dir),
                    "kind": policy.kind,
                    "variant": policy.config.variant,
                    "seed": seed,
                    "observation": to_dict(policy.config.observation),
                },
            )
        )
    return rows


def write_evaluation(result: dict[str, Any], out: str | Path) -> tuple[Path, Path]:
    """Write the JSON and, beside it (same stem, ``.png``), the ratio histogram and outcomes."""
    from uavnav.report.held_out import evaluation_figure

    out = Path(out)
    write_json(out, result)
    png = out.with_suffix(".png")
    evaluation_figure(result, png)
    return out, png
