"""Read a finished ``uavnav compare`` folder (docs/run-folder.md) into typed records.

Everything the report draws comes from these files, so a missing or malformed file is refused
here, up front, with a :class:`~uavnav.errors.RunFolderError` naming the file and what was
expected, before any figure is drawn.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml

from uavnav.errors import MapError, RunFolderError
from uavnav.maps import GridMap
from uavnav.report.style import learner_order
from uavnav.runs import METRIC_COLUMNS

T = TypeVar("T")

#: The numeric per-episode curves of ``metrics.csv``.
CURVES: tuple[str, ...] = ("reward", "steps", "loss", "epsilon", "success_rate", "mean_q")

_EVAL_SEED_KEYS = ("seed", "success", "steps", "outcome", "path", "greedy_actions")
_FLIGHT_KEYS = (
    "label",
    "seed",
    "grid_path",
    "waypoints_cells",
    "planned_length_cells",
    "rmse_m",
    "t",
    "reference",
    "flown",
)


@dataclass(frozen=True)
class SeedMetrics:
    """One seed's training log: every column of ``metrics.csv`` as an array over episodes."""

    seed: int
    episode: np.ndarray
    """Episode labels as written, sorted ascending (int)."""
    columns: dict[str, np.ndarray]
    """``reward, steps, loss, epsilon, success, success_rate, mean_q`` (float, NaN kept)."""

    @property
    def n_episodes(self) -> int:
        return len(self.episode)


@dataclass(frozen=True)
class GreedyEval:
    """One seed's greedy roll-out from ``eval.json``."""

    seed: int
    success: bool
    steps: int
    outcome: str
    path: np.ndarray
    """Visited cells (n, 3), start inclusive."""
    greedy_actions: np.ndarray
    """(R, C, A) action index per cell, −1 on obstacles."""


@dataclass(frozen=True)
class Flight:
    """One flown path from ``flight/<variant>.json``; positions in metres, times in seconds."""

    seed: int
    grid_path: np.ndarray
    waypoints_cells: np.ndarray
    planned_length_cells: float
    rmse_m: float
    t: np.ndarray
    reference: np.ndarray
    flown: np.ndarray
    record: dict[str, Any]
    """The record as read (every other documented field)."""


@dataclass(frozen=True)
class LearnerRun:
    """Everything one learner left in the run folder."""

    name: str
    metrics: dict[int, SeedMetrics]
    evals: dict[int, GreedyEval]
    flights: list[Flight]
    learning_vs_rule: dict[str, Any] | None = None
    """``eval.json``'s ``learning_vs_rule`` for a tie-break learner (rule agreement, the network
    alone at δ = 0, the δ probe); None for other learners and runs written before it existed."""

    @property
    def seeds(self) -> list[int]:
        return sorted(self.metrics)

    def representative_seed(self) -> int:
        """The seed drawn in single-seed views: the first that flew, else the first evaluated."""
        flown = sorted({f.seed for f in self.flights})
        if flown:
            return flown[0]
        ok = sorted(s for s, e in self.evals.items() if e.success)
        return ok[0] if ok else sorted(self.evals)[0]

    def flight(self, seed: int) -> Flight | None:
        return next((f for f in self.flights if f.seed == seed), None)


@dataclass(frozen=True)
class Reference:
    """A planner reference from ``references.json`` (grid cells / grid units)."""

    steps: int
    length: float
    waypoints: np.ndarray


@dataclass(frozen=True)
class RunData:
    """A compare run, validated: the learners trained to the end, and those that are not."""

    root: Path
    grid: GridMap
    manifest: dict[str, Any]
    config: dict[str, Any]
    config_text: str
    references: dict[str, Reference]
    learners: dict[str, LearnerRun]
    rule: dict[str, dict[str, Any]] = field(default_factory=dict)
    """``references.json``'s ``rule`` and ``rule_memory``: the learning-free rule's greedy
    roll-out (``success``, ``steps``, ``outcome``; ``length`` and ``waypoints`` when it arrives)
    without and with the visit memory. Empty for runs written before they were recorded."""
    missing: dict[str, str] = field(default_factory=dict)
    """Learners the run lists (manifest ``variants``) or began, but that have no ``eval.json``
    (or were never flown), with why: name → ``"not trained to the end (40 of 100 episodes)"``.
    The report shows them and leaves them out of every table, figure and claim."""


def _need(path: Path, what: str) -> Path:
    if not path.exists():
        raise RunFolderError(
            f"{path} is missing: {path.parent if what != 'folder' else path} is not a finished "
            f"`uavnav compare` run ({what} expected, see docs/run-folder.md)"
        )
    return path


def read_json(path: Path, what: str) -> Any:
    _need(path, what)
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunFolderError(f"{path} is not valid JSON ({what}): {exc}") from exc


def _read_yaml(path: Path, what: str) -> tuple[dict[str, Any], str]:
    """A YAML mapping and its text; unreadable, corrupt or not a mapping → RunFolderError."""
    try:
        text = path.read_text()
        data = yaml.safe_load(text)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise RunFolderError(f"{path} is not valid YAML ({what}): {exc}") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise RunFolderError(f"{path} must hold a YAML mapping ({what})")
    return data, text


def _cells(value: Any, where: str, *, allow_empty: bool = False) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.size == 0 and allow_empty:
        return arr.reshape(0, 3)
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) == 0:
        raise RunFolderError(f"{where} must be a non-empty list of [x, y, z] triples")
    return arr


def read_metrics(path: Path, variant: str, episodes: int | None = None) -> dict[int, SeedMetrics]:
    """Parse ``metrics.csv`` into one :class:`SeedMetrics` per seed.

    A file cut short (a row with fewer fields, seeds with different numbers of episodes, or
    fewer than ``episodes`` per seed) or not readable as CSV is refused, naming it.
    """
    _need(path, "training metrics")
    try:
        rows = _read_metric_rows(path, variant)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise RunFolderError(f"{path} is not a readable CSV file: {exc}") from exc
    if not rows:
        raise RunFolderError(f"{path} has no episodes")
    counts = {seed: len(seed_rows) for seed, seed_rows in rows.items()}
    if len(set(counts.values())) > 1:
        raise RunFolderError(
            f"{path} is truncated or corrupt: seeds have different numbers of episodes "
            f"({', '.join(f'seed {s}: {n}' for s, n in sorted(counts.items()))})"
        )
    if episodes is not None and min(counts.values()) != episodes:
        raise RunFolderError(
            f"{path} is truncated or corrupt: {min(counts.values())} episodes per seed, the "
            f"learner's config.yaml says {episodes}"
        )
    out: dict[int, SeedMetrics] = {}
    for seed, seed_rows in rows.items():
        try:
            episode = np.array([int(r["episode"]) for r in seed_rows])
            cols = {
                c: np.array([float(r[c]) if r[c] != "" else math.nan for r in seed_rows])
                for c in (*CURVES, "success")
            }
        except ValueError as exc:
            raise RunFolderError(f"{path}, seed {seed}: a value is not a number ({exc})") from exc
        if len(np.unique(episode)) != len(episode):
            raise RunFolderError(f"{path}, seed {seed}: an episode appears twice")
        order = np.argsort(episode, kind="stable")
        out[seed] = SeedMetrics(
            seed=seed, episode=episode[order], columns={c: v[order] for c, v in cols.items()}
        )
    return out


#: Key under which DictReader puts the fields of a row beyond the header's.
_EXTRA = "\0extra"


def _read_metric_rows(path: Path, variant: str) -> dict[int, list[dict[str, str]]]:
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh, restkey=_EXTRA, restval=None)
        header = reader.fieldnames or []
        missing = [c for c in METRIC_COLUMNS if c not in header]
        if missing:
            raise RunFolderError(
                f"{path} lacks column(s) {missing}; expected {', '.join(METRIC_COLUMNS)}"
            )
        rows: dict[int, list[dict[str, str]]] = {}
        for row in reader:
            line = reader.line_num
            extra = row.pop(_EXTRA, None)
            if extra is not None or any(v is None for v in row.values()):
                fields = sum(v is not None for v in row.values()) + len(extra or [])
                raise RunFolderError(
                    f"{path} line {line} has {fields} fields, the header {len(header)}: the file "
                    "is truncated or corrupt"
                )
            if row["variant"] != variant:
                raise RunFolderError(
                    f"{path} line {line}: variant {row['variant']!r}, expected {variant!r} "
                    "(the folder's name)"
                )
            try:
                rows.setdefault(int(row["seed"]), []).append(row)
            except ValueError:
                raise RunFolderError(
                    f"{path} line {line}: seed {row['seed']!r} is not an integer"
                ) from None
    return rows


def read_eval(path: Path, grid: GridMap) -> dict[int, GreedyEval]:
    """Parse ``eval.json``; greedy action fields must have the map's shape."""
    data = read_json(path, "greedy evaluation")
    seeds = data.get("seeds") if isinstance(data, dict) else None
    if not isinstance(seeds, list) or not seeds:
        raise RunFolderError(f"{path} must hold a non-empty list under 'seeds'")
    out: dict[int, GreedyEval] = {}
    for i, rec in enumerate(seeds):
        where = f"{path} seeds[{i}]"
        lacking = [k for k in _EVAL_SEED_KEYS if k not in rec]
        if lacking:
            raise RunFolderError(f"{where} lacks key(s) {lacking}")
        actions = np.asarray(rec["greedy_actions"], dtype=np.int64)
        if actions.shape != grid.shape:
            raise RunFolderError(
                f"{where}: greedy_actions has shape {actions.shape}, expected the map's "
                f"{grid.shape}"
            )
        if actions.min() < -1 or actions.max() > 5:
            raise RunFolderError(f"{where}: greedy_actions must be -1 (obstacle) or 0..5")
        if rec["outcome"] not in ("goal", "obstacle", "timeout"):
            raise RunFolderError(
                f"{where}: outcome {rec['outcome']!r}, expected goal, obstacle or timeout"
            )
        seed = int(rec["seed"])
        out[seed] = GreedyEval(
            seed=seed,
            success=bool(rec["success"]),
            steps=int(rec["steps"]),
            outcome=str(rec["outcome"]),
            path=_cells(rec["path"], f"{where}.path").astype(np.int64),
            greedy_actions=actions,
        )
    return out


def read_flights(path: Path) -> list[Flight]:
    """Parse a ``flight.json`` list of flown paths."""
    data = read_json(path, "flight records")
    if not isinstance(data, list):
        raise RunFolderError(f"{path} must hold a list of flight records")
    out = []
    for i, rec in enumerate(data):
        where = f"{path} [{i}]"
        lacking = [k for k in _FLIGHT_KEYS if k not in rec]
        if lacking:
            raise RunFolderError(f"{where} lacks key(s) {lacking}")
        t = np.asarray(rec["t"], dtype=float)
        ref = _cells(rec["reference"], f"{where}.reference")
        flown = _cells(rec["flown"], f"{where}.flown")
        if not (len(t) == len(ref) == len(flown)):
            raise RunFolderError(
                f"{where}: t, reference and flown must have one entry per sample, got "
                f"{len(t)}, {len(ref)}, {len(flown)}"
            )
        out.append(
            Flight(
                seed=int(rec["seed"]),
                grid_path=_cells(rec["grid_path"], f"{where}.grid_path"),
                waypoints_cells=_cells(rec["waypoints_cells"], f"{where}.waypoints_cells"),
                planned_length_cells=float(rec["planned_length_cells"]),
                rmse_m=float(rec["rmse_m"]),
                t=t,
                reference=ref,
                flown=flown,
                record=rec,
            )
        )
    return out


def read_references(path: Path) -> dict[str, Reference]:
    """Parse ``references.json`` (A* and any-angle)."""
    data = read_json(path, "planner references")
    out = {}
    for name in ("astar", "anyangle"):
        rec = data.get(name) if isinstance(data, dict) else None
        if not isinstance(rec, dict) or any(k not in rec for k in ("steps", "length", "waypoints")):
            raise RunFolderError(f"{path} must hold {name!r}: {{steps, length, waypoints}}")
        out[name] = Reference(
            steps=int(rec["steps"]),
            length=float(rec["length"]),
            waypoints=_cells(rec["waypoints"], f"{path} {name}.waypoints"),
        )
    return out


def read_rule_references(path: Path) -> dict[str, dict[str, Any]]:
    """``rule`` and ``rule_memory`` of ``references.json`` (absent in older runs: empty)."""
    data = read_json(path, "planner references")
    out: dict[str, dict[str, Any]] = {}
    for name in RULE_REFERENCES:
        rec = data.get(name) if isinstance(data, dict) else None
        if rec is None:
            continue
        if not isinstance(rec, dict) or any(k not in rec for k in ("success", "steps")):
            raise RunFolderError(f"{path}: {name!r} must hold {{success, steps, ...}}")
        for key in ("waypoints", "cells"):
            if rec["success"] and key in rec:
                rec = {**rec, key: _cells(rec[key], f"{path} {name}.{key}").astype(np.int64)}
        out[name] = rec
    return out


def read_learning_vs_rule(path: Path, evals: dict[int, GreedyEval]) -> dict[str, Any] | None:
    """``learning_vs_rule`` of ``eval.json``, checked against its seeds (None when absent)."""
    data = read_json(path, "greedy evaluation")
    rec = data.get("learning_vs_rule") if isinstance(data, dict) else None
    if rec is None:
        return None
    keys = ("rule_agreement", "learned_only", "delta_probe")
    if not isinstance(rec, dict) or any(k not in rec for k in keys):
        raise RunFolderError(f"{path}: learning_vs_rule must hold {list(keys)}")
    if len(rec["rule_agreement"]) != len(evals) or len(rec["learned_only"]) != len(evals):
        raise RunFolderError(
            f"{path}: learning_vs_rule lists another number of seeds than 'seeds' ({len(evals)})"
        )
    return rec


#: The learning-free references of ``references.json``, without and with the visit memory.
RULE_REFERENCES = ("rule", "rule_memory")


def _learner_episodes(folder: Path) -> int | None:
    """``episodes`` of a learner's own ``config.yaml`` (None when the folder has none)."""
    path = folder / "config.yaml"
    if not path.is_file():
        return None
    config, _ = _read_yaml(path, "the learner's resolved config")
    episodes = config.get("episodes")
    if episodes is not None and not isinstance(episodes, int):
        raise RunFolderError(f"{path}: episodes must be an integer, got {episodes!r}")
    return episodes


def _episodes_done(folder: Path) -> int | None:
    """What ``checkpoints/progress.json`` records (None: no readable record)."""
    path = folder / "checkpoints" / "progress.json"
    try:
        done = json.loads(path.read_text()).get("episodes_done")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError):
        return None
    return done if isinstance(done, int) else None


def unfinished_reason(folder: Path) -> str:
    """Why a learner's folder (``train/<variant>``, without ``eval.json``) is not reportable."""
    if not folder.is_dir():
        return "not trained to the end: not started"
    done = _episodes_done(folder)
    try:
        episodes = _learner_episodes(folder)
    except RunFolderError:
        episodes = None
    if done is None:
        return "not trained to the end: no episode checkpointed"
    of = f" of {episodes}" if episodes is not None else ""
    return f"not trained to the end: {done}{of} episodes"


#: What the report suggests for learners that are missing.
RESUME_HINT = (
    "`uavnav compare MAP --out DIR --resume` (with the run's options) trains what is missing"
)


def expected_learners(manifest: dict[str, Any], train: Path) -> list[str]:
    """The learners of a compare run: those its manifest lists (``variants``) and any other
    ``train/<variant>/`` folder, in report order."""
    listed = manifest.get("variants")
    names = set(listed) if isinstance(listed, list) else set()
    if train.is_dir():
        names |= {p.name for p in train.iterdir() if p.is_dir()}
    return learner_order(sorted(str(n) for n in names))


def _whole(path: Path, read: Callable[..., T], *args: Any) -> T:
    """``read(path, *args)``, with any shape a record should not have (a number where a list
    belongs, a missing key deeper down) refused as a RunFolderError naming the file."""
    try:
        return read(path, *args)
    except RunFolderError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise RunFolderError(
            f"{path} is truncated or corrupt (see docs/run-folder.md): {exc!r}"
        ) from exc


def load_run(run_dir: str | Path) -> RunData:
    """Read and check every file of a compare run.

    A learner without ``eval.json`` (not trained to the end), or trained but never flown, is
    listed in :attr:`RunData.missing` instead of refused, so a killed comparison can still be
    reported; a run with no finished learner at all is refused. Files that exist must be whole:
    a corrupt manifest, config, metrics, evaluation or flight file is refused, naming it.
    """
    root = Path(run_dir)
    if not root.is_dir():
        raise RunFolderError(f"run folder {root} does not exist or is not a folder")
    manifest = read_json(root / "manifest.json", "run manifest")
    if not isinstance(manifest, dict):
        raise RunFolderError(f"{root / 'manifest.json'} must hold a JSON object (run manifest)")
    config_path = _need(root / "config.yaml", "resolved config")
    config, config_text = _read_yaml(config_path, "resolved config")
    map_path = _need(root / "map.npz", "map saved by the compare run")
    try:
        grid = GridMap.load(map_path, name=(manifest.get("map") or {}).get("name"))
    except MapError as exc:
        raise RunFolderError(f"{map_path}: {exc}") from exc
    references = _whole(root / "references.json", read_references)
    train = root / "train"
    names = expected_learners(manifest, train)
    if not names:
        _need(train, "folder")
        raise RunFolderError(f"{train} holds no learner folder (train/<variant>/ expected)")
    learners: dict[str, LearnerRun] = {}
    missing: dict[str, str] = {}
    for name in names:
        folder = train / name
        if not (folder / "eval.json").is_file():
            missing[name] = unfinished_reason(folder)
            continue
        metrics = read_metrics(folder / "metrics.csv", name, _learner_episodes(folder))
        evals = _whole(folder / "eval.json", read_eval, grid)
        if set(evals) != set(metrics):
            raise RunFolderError(
                f"{folder}: eval.json has seeds {sorted(evals)}, metrics.csv {sorted(metrics)}; "
                "one of them is truncated or from another run"
            )
        flight_path = root / "flight" / f"{name}.json"
        if flight_path.exists():
            flights = _whole(flight_path, read_flights)
        elif any(e.success for e in evals.values()):
            missing[name] = f"trained but not flown: flight/{name}.json is absent"
            continue
        else:
            flights = []
        learners[name] = LearnerRun(
            name=name,
            metrics=metrics,
            evals=evals,
            flights=flights,
            learning_vs_rule=_whole(folder / "eval.json", read_learning_vs_rule, evals),
        )
    if not learners:
        listed = ", ".join(f"{n} ({why})" for n, why in missing.items())
        raise RunFolderError(
            f"{root} has no learner trained to the end, nothing to report: {listed}; {RESUME_HINT}"
        )
    return RunData(
        root=root,
        grid=grid,
        manifest=manifest,
        config=config,
        config_text=config_text,
        references=references,
        learners=learners,
        rule=_whole(root / "references.json", read_rule_references),
        missing=missing,
    )
