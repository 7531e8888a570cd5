"""Run folders: refuse to clobber, record what produced them, and check a resume matches.

Every command that writes results calls :func:`open_run_folder` before any work starts. A
folder holding another run is refused unless ``force`` (start over) or ``resume`` (continue;
config and uavnav version must match what the folder recorded).
"""

from __future__ import annotations

import datetime as _dt
import importlib.metadata
import json
import platform
import shutil
import sys
from pathlib import Path
from typing import Any

import yaml

from uavnav import __version__
from uavnav.errors import RunFolderError
from uavnav.io import write_json, write_text

#: Columns of ``metrics.csv``, in the documented order (docs/run-folder.md).
METRIC_COLUMNS: tuple[str, ...] = (
    "variant",
    "seed",
    "episode",
    "reward",
    "steps",
    "loss",
    "epsilon",
    "success",
    "success_rate",
    "mean_q",
)

LIBRARIES = ("jax", "jaxlib", "optax", "numpy", "scipy", "gymnasium", "scikit-image", "matplotlib")


def versions() -> dict[str, str]:
    """uavnav, Python and the libraries whose versions can change a result."""
    out = {"uavnav": __version__, "python": platform.python_version()}
    for name in LIBRARIES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "absent"
    return out


def open_run_folder(
    out: str | Path,
    config: dict[str, Any],
    *,
    kind: str,
    force: bool = False,
    resume: bool = False,
    extra: dict[str, Any] | None = None,
) -> bool:
    """Prepare ``out`` for a run of ``kind`` with resolved ``config`` (a plain dict).

    Returns True when resuming an existing run. Writes ``config.yaml`` and ``manifest.json``.
    """
    out = Path(out)
    if force and resume:
        raise RunFolderError("give --force (start over) or --resume (continue), not both")
    if out.exists() and not out.is_dir():
        raise RunFolderError(f"output path {out} exists and is not a folder")
    occupied = out.is_dir() and any(out.iterdir())
    if resume:
        if not occupied or not (out / "manifest.json").is_file():
            raise RunFolderError(f"--resume {out}: no run to resume there (no manifest.json)")
        manifest = json.loads((out / "manifest.json").read_text())
        if manifest.get("kind") != kind:
            raise RunFolderError(
                f"--resume {out}: that folder holds a {manifest.get('kind')!r} run, not {kind!r}"
            )
        if manifest.get("versions", {}).get("uavnav") != __version__:
            raise RunFolderError(
                f"--resume {out}: written by uavnav {manifest.get('versions', {}).get('uavnav')}, "
                f"this is {__version__}; start a new run"
            )
        saved = yaml.safe_load((out / "config.yaml").read_text())
        if saved != json.loads(json.dumps(config)):
            diff = sorted(_diff_keys(saved, config))
            raise RunFolderError(
                f"--resume {out}: the config differs from the one the run started with "
                f"(keys {diff[:8]}); resume with the same options or start a new folder"
            )
        return True
    if occupied:
        if not force:
            raise RunFolderError(
                f"output folder {out} already holds files; pass --force to overwrite it or "
                "--resume to continue the run in it"
            )
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "config.yaml", yaml.safe_dump(json.loads(json.dumps(config)), sort_keys=False))
    manifest = {
        "kind": kind,
        "versions": versions(),
        "command": sys.argv,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        **(extra or {}),
    }
    write_json(out / "manifest.json", manifest)
    return False


def _diff_keys(a: Any, b: Any, prefix: str = "") -> set[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        keys: set[str] = set()
        for k in set(a) | set(b):
            keys |= _diff_keys(a.get(k), b.get(k), f"{prefix}{k}.")
        return keys
    return set() if json.dumps(a) == json.dumps(b) else {prefix.rstrip(".")}
