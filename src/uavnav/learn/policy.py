"""Trained policies of finished run folders, loaded to act on maps they were not trained on.

A folder is refused (RunFolderError) before any roll-out when it is of another uavnav version,
unfinished (it says how far it got and which command finishes it), corrupt, or holds a
checkpoint of another observation encoding or shape.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import numpy as np

from uavnav import __version__
from uavnav.config.convert import from_dict, missing_fields
from uavnav.config.user_files import read_yaml
from uavnav.errors import ConfigError, MapError, RunFolderError, first_few
from uavnav.learn.bank import map_bank
from uavnav.learn.checkpoint import load_state
from uavnav.learn.config import TrainConfig
from uavnav.learn.generalist import GeneralistConfig, observation_record
from uavnav.learn.initial_state import seed_keys
from uavnav.learn.networks import QParams
from uavnav.learn.state import TrainState, policy_params
from uavnav.learn.train import make_train
from uavnav.maps.generate import generate
from uavnav.maps.grid import GridMap
from uavnav.mdp.observations import ObservationConfig
from uavnav.records.progress_file import PROGRESS_FILE, read_episodes_done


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


def read_run_config(path: Path, cls: type[Any]) -> Any:
    """A run folder's ``config.yaml`` as ``cls``; unreadable, corrupt or invalid → RunFolderError
    naming the file."""
    try:
        data = read_yaml(path)
        if not data:
            raise RunFolderError(f"{path} is empty; the run folder is damaged")
        config = from_dict(cls, data)  # an unknown key or a bad value is named first
        missing = missing_fields(cls, data)
        if missing:
            raise RunFolderError(
                f"{path} lacks {first_few(missing)} (the run wrote every field, so the file was "
                "cut short or edited); the run folder is damaged"
            )
        return config
    except (UnicodeDecodeError, OSError) as exc:
        raise RunFolderError(f"{path} cannot be read as YAML: {exc}") from exc
    except ConfigError as exc:
        text = str(exc)
        raise RunFolderError(text if str(path) in text else f"{path}: {text}") from exc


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
    done = read_episodes_done(run)
    if not (run / marker).is_file():
        raise _unfinished(run, kind, done, episodes, f"it has no {marker}")
    if done is not None and done < episodes:
        raise _unfinished(run, kind, done, episodes, PROGRESS_FILE.as_posix())


def read_manifest(run_dir: Path) -> dict[str, Any]:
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
    manifest = read_manifest(run)
    kind = manifest.get("kind")
    config_path = run / "config.yaml"
    if kind == "generalist":
        gcfg = read_run_config(config_path, GeneralistConfig)
        tcfg, shape = gcfg.train, gcfg.maps.shape
        recorded = manifest.get("observation", {})
        mine = observation_record(tcfg.observation, shape)
        if {k: recorded.get(k) for k in mine} != mine:
            raise RunFolderError(
                f"{run}: manifest.json records observation {recorded}, config.yaml says {mine}"
            )
        grids = [generate(gcfg.maps, s) for s in gcfg.map_seeds[:1]]
        if tcfg.learner.network == "planner":  # its state keeps a value map per training map
            grids = grids * gcfg.train_maps
    elif kind == "train":
        tcfg = read_run_config(config_path, TrainConfig)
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
    if tcfg.learner.network == "mlp":  # the planner reads the map, not the observation
        _check_checkpoint_encoding(ckpt, tcfg.observation, shape)
    # The checkpoint's structure, traced, not computed: a planner would plan every map.
    like: TrainState = jax.eval_shape(make_train(tcfg, map_bank(grids)).init, seed_keys(tcfg.seeds))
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
