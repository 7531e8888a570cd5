"""Read a whole finished ``uavnav compare`` folder (docs/run-folder.md) into a :class:`RunData`.

This is the folder's level: which learners the run lists, which of them trained to the end (the
others are reported as missing, with why, so a killed comparison can still be reported), and
that the files of those that did agree with each other. Every file itself is parsed by
:mod:`uavnav.report.read_files`; a file that exists must be whole, or it is refused, naming it,
before any figure is drawn.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from uavnav.errors import MapError, RunFolderError
from uavnav.maps import GridMap
from uavnav.records.eval_file import read_eval
from uavnav.records.flight_file import read_flights
from uavnav.records.json_file import parse_whole, read_json
from uavnav.records.progress_file import read_episodes_done
from uavnav.records.references_file import read_references
from uavnav.report.read_files import (
    read_learner_config,
    read_metrics,
    read_run_yaml,
    read_unknown_map_rows,
    require_file,
)
from uavnav.report.run_data import LearnerRun, RunData
from uavnav.report.style import learner_order

T = TypeVar("T")


def _learner_episodes(folder: Path) -> int | None:
    """``episodes`` of a learner's own ``config.yaml`` (None when the folder has none)."""
    path = folder / "config.yaml"
    if not path.is_file():
        return None
    config, _ = read_run_yaml(path, "the learner's resolved config")
    episodes = config.get("episodes")
    if episodes is not None and not isinstance(episodes, int):
        raise RunFolderError(f"{path}: episodes must be an integer, got {episodes!r}")
    return episodes


def unfinished_reason(folder: Path) -> str:
    """Why a learner's folder (``train/<variant>``, without ``eval.json``) is not reportable."""
    if not folder.is_dir():
        return "not trained to the end: not started"
    done = read_episodes_done(folder)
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
    """``read(path, *args)``, a malformed shape refused naming the file (see
    :func:`uavnav.records.json_file.parse_whole`)."""
    return parse_whole(path, lambda: read(path, *args))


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
    config_path = require_file(root / "config.yaml", "resolved config")
    config, config_text = read_run_yaml(config_path, "resolved config")
    map_path = require_file(root / "map.npz", "map saved by the compare run")
    try:
        grid = GridMap.load(map_path, name=(manifest.get("map") or {}).get("name"))
    except MapError as exc:
        raise RunFolderError(f"{map_path}: {exc}") from exc
    references = read_references(root / "references.json")
    train = root / "train"
    names = expected_learners(manifest, train)
    if not names:
        require_file(train, "folder")
        raise RunFolderError(f"{train} holds no learner folder (train/<variant>/ expected)")
    learners: dict[str, LearnerRun] = {}
    missing: dict[str, str] = {}
    for name in names:
        folder = train / name
        if not (folder / "eval.json").is_file():
            missing[name] = unfinished_reason(folder)
            continue
        metrics = read_metrics(folder / "metrics.csv", name, _learner_episodes(folder))
        evaluation = read_eval(folder / "eval.json", grid.shape)
        evals = evaluation.by_seed()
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
            learning_vs_rule=evaluation.learning_vs_rule,
            config=read_learner_config(folder / "config.yaml"),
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
        references=references.planners(),
        learners=learners,
        rule=references.rules(),
        mdp_planning=references.mdp_planning,
        unknown_map=read_unknown_map_rows(root / "navigate"),
        missing=missing,
    )
