"""Parse each file of a compare run folder (docs/run-folder.md) into its typed records.

One reader per file: ``metrics.csv`` and a learner's ``config.yaml`` (``eval.json``,
``references.json``, ``flight/<variant>.json`` and ``navigate/NAME.json`` are read by their
modules of :mod:`uavnav.records`: ``eval_file``, ``references_file``, ``flight_file``,
``navigate_file``). Each checks what
it reads and refuses a missing or malformed file with a :class:`~uavnav.errors.RunFolderError`
naming the file and what was expected, so no figure is drawn from a broken record. Which files a
folder must hold is :mod:`uavnav.report.load_run`'s.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uavnav.errors import RunFolderError
from uavnav.learn.config import TrainConfig
from uavnav.records.json_file import require_file
from uavnav.records.navigate_file import NavigateFile, read_navigate
from uavnav.report.run_data import CURVES, SeedMetrics
from uavnav.run_folder import METRIC_COLUMNS


def read_run_yaml(path: Path, what: str) -> tuple[dict[str, Any], str]:
    """A YAML file uavnav wrote in a run folder, as a mapping and its text; unreadable, corrupt
    or not a mapping → RunFolderError (the user files of maps and configs are read strictly by
    :mod:`uavnav.config.user_files`)."""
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


def read_metrics(path: Path, variant: str, episodes: int | None = None) -> dict[int, SeedMetrics]:
    """Parse ``metrics.csv`` into one :class:`SeedMetrics` per seed.

    A file cut short (a row with fewer fields, seeds with different numbers of episodes, or
    fewer than ``episodes`` per seed) or not readable as CSV is refused, naming it.
    """
    require_file(path, "training metrics")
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


def read_learner_config(path: Path) -> TrainConfig:
    """A learner's ``train/<variant>/config.yaml``: the TrainConfig it trained with, every field
    given (its card is built from it); anything less → RunFolderError naming the file."""
    from uavnav.learn.policy import read_run_config

    require_file(path, "the learner's resolved config")
    return read_run_config(path, TrainConfig)


def read_unknown_map_rows(folder: Path) -> dict[str, NavigateFile]:
    """``navigate/NAME.json`` of a compare run with a sensor, by name (empty: no folder)."""
    if not folder.is_dir():
        return {}
    return {path.stem: read_navigate(path) for path in sorted(folder.glob("*.json"))}
