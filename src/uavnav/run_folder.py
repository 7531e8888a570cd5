"""Run folders: refuse to clobber, record what produced them, and check a resume matches.

Every command that writes results calls :func:`open_run_folder` before any work starts. A
folder holding another run is refused unless ``force`` (start over) or ``resume`` (continue;
config and uavnav version must match what the folder recorded).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import fnmatch
import hashlib
import importlib.metadata
import json
import os
import platform
import shutil
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from uavnav import __version__
from uavnav.errors import RunFolderError, UavnavError, error_detail, first_few
from uavnav.io import write_json, write_text

if TYPE_CHECKING:
    from uavnav.maps.grid import GridMap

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

LIBRARIES = ("jax", "jaxlib", "optax", "numpy", "scipy", "gymnasium", "matplotlib")


def versions() -> dict[str, str]:
    """uavnav, Python and the libraries whose versions can change a result."""
    out = {"uavnav": __version__, "python": platform.python_version()}
    for name in LIBRARIES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "absent"
    return out


#: What a run of each kind writes at the top of its folder (names or glob patterns). ``--force``
#: removes these and nothing else: a folder that also holds anything not listed is refused, so a
#: user's own files are never deleted.
RUN_ENTRIES: dict[str, frozenset[str]] = {
    "train": frozenset(
        {"config.yaml", "manifest.json", "map.npz", "metrics.csv", "eval.json", "tb", "checkpoints"}
    ),
    "compare": frozenset(
        {
            "config.yaml",
            "manifest.json",
            "map.npz",
            "references.json",
            "train",
            "flight",
            "navigate",
            "figures",
            "animation.gif",
            "animation.mp4",
            "viewer.html",
            "viewer_unknown.html",
            "report.md",
            "report.html",
            "summary.json",
            "generalist.json",
            "generalist.png",
        }
    ),
    "generalist": frozenset(
        {
            "config.yaml",
            "manifest.json",
            "metrics.csv",
            "tb",
            "checkpoints",
            "heldout.json",
            "heldout.png",
            "training.png",
        }
    ),
    "sweep": frozenset(
        {
            "config.yaml",
            "manifest.json",
            "cells.yaml",
            "cells",
            "maps",
            "results.csv",
            "results.png",
            "ray",
        }
    ),
    "navigate": frozenset(
        {
            "config.yaml",
            "manifest.json",
            "navigate.json",
            "belief_seed*.npz",
            "scans",
            "viewer.html",
            "flight_seed*.json",  # --fly
            "monte_carlo_seed*.json",  # --fly --trials N
        }
    ),
    "flight": frozenset(
        {
            "config.yaml",
            "manifest.json",
            "flight.json",
            "navigate.json",
            "path3d.png",
            "top_view.png",
            "axes.png",
            "exports",
            "monte_carlo.json",
            "monte_carlo.png",
        }
    ),
}


def read_manifest(folder: str | Path) -> dict[str, Any]:
    """``folder/manifest.json`` as a dict; a missing or unreadable one is a RunFolderError."""
    path = Path(folder) / "manifest.json"
    if not path.is_file():
        raise RunFolderError(f"{folder} holds no uavnav run (no manifest.json)")
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunFolderError(
            f"{path} is not valid JSON ({exc}); the run folder is damaged"
        ) from None
    if not isinstance(manifest, dict):
        raise RunFolderError(f"{path} must hold a JSON object; the run folder is damaged")
    return manifest


def read_saved_config(folder: str | Path) -> Any:
    """``folder/config.yaml`` as plain data; a missing or unreadable one is a RunFolderError."""
    path = Path(folder) / "config.yaml"
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RunFolderError(f"{folder} has no config.yaml; the run folder is damaged") from None
    except (UnicodeDecodeError, yaml.YAMLError) as exc:
        raise RunFolderError(
            f"{path} is not valid YAML ({exc}); the run folder is damaged"
        ) from None


def map_digest(grid: GridMap) -> str:
    """SHA-256 of a map's contents (occupancy, start, goal, cell size, origin), not its name:
    a resumed run must continue on the very map it started on."""
    digest = hashlib.sha256()
    digest.update(repr((grid.shape, grid.start, grid.goal, grid.cell_size, grid.origin)).encode())
    digest.update(np.packbits(np.ascontiguousarray(grid.occupancy, dtype=bool)).tobytes())
    return digest.hexdigest()


def _started_digest(out: Path, manifest: dict[str, Any]) -> str | None:
    """The digest of the map a run started on: from its manifest, or (runs written before the
    manifest recorded it) from the ``map.npz`` it saved."""
    if "map_sha256" in manifest:
        return str(manifest["map_sha256"])
    if (out / "map.npz").is_file():
        from uavnav.maps.grid import GridMap

        return map_digest(GridMap.load(out / "map.npz"))
    return None


def _refuse_dangerous(out: Path) -> None:
    """--force never removes the working directory, one of its parents, or the home folder."""
    target = out.resolve()
    here = Path.cwd().resolve()
    if target == here or target in here.parents:
        raise RunFolderError(
            f"--force would remove {out}, which is the current folder or one of its parents; "
            "give --out a folder of its own"
        )
    if target == Path.home().resolve() or target == Path(target.anchor):
        raise RunFolderError(f"--force refuses to remove {out}; give --out a folder of its own")


def clear_run_folder(out: Path, kind: str) -> None:
    """Remove what a run of ``kind`` wrote in ``out``, after checking that is all it holds."""
    _check_clearable(out, kind)
    for entry in out.iterdir():
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


def _check_clearable(out: Path, kind: str) -> None:
    """Refuse ``--force`` on ``out`` unless it holds only what a run of ``kind`` writes."""
    _refuse_dangerous(out)
    try:
        manifest = read_manifest(out)
    except RunFolderError as exc:
        raise RunFolderError(
            f"--force refuses to empty {out}: it is not a uavnav run folder ({exc}); "
            "remove it yourself or choose another --out"
        ) from None
    if manifest.get("kind") != kind:
        raise RunFolderError(
            f"--force refuses to replace the {manifest.get('kind')!r} run in {out} with a "
            f"{kind!r} run; choose another --out"
        )
    ours = RUN_ENTRIES[kind]
    foreign = sorted(
        p.name
        for p in out.iterdir()
        if not any(fnmatch.fnmatchcase(p.name, entry) for entry in ours)
        and not _is_temporary(p.name, ours)
    )
    if foreign:
        raise RunFolderError(
            f"--force refuses to empty {out}: it holds files no {kind} run writes "
            f"({first_few(foreign)}); "
            "move them or choose another --out"
        )


def _is_temporary(name: str, ours: frozenset[str]) -> bool:
    """A temporary file an interrupted atomic write of one of ``ours`` left behind
    (``.metrics.k3j9x2ab.csv``, see :func:`uavnav.io.atomic_path`); a user's dotfile is not."""
    return any(fnmatch.fnmatchcase(name, f".{Path(entry).stem}.*") for entry in ours)


def check_writable(path: str | Path, *, folder: bool = False) -> None:
    """Refuse before any work an output path that cannot be written: a file where a folder is
    needed on the way, or a folder that admits no new file. The one check every writing command
    makes (through :func:`refuse_overwrite` or :func:`open_run_folder`): it creates and removes a
    file in the deepest folder that exists, since a permission check alone passes for root and
    for folders such as /proc. ``folder``: ``path`` is an output folder to create."""
    path = Path(path)
    what = (
        f"cannot create output folder {path}"
        if folder and not path.is_dir()
        else f"cannot write {path}"
    )
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir() and probe != path:
        raise RunFolderError(f"{what}: {probe} is a file, not a folder")
    where = probe if probe.is_dir() else probe.parent
    try:
        fd, tmp = tempfile.mkstemp(prefix=".uavnav-write-check.", dir=where)
    except OSError as exc:
        reason = exc.strerror or error_detail(exc)
        raise RunFolderError(f"{what}: {reason} (no new file can be made in {where})") from None
    os.close(fd)
    os.unlink(tmp)


#: Files a run writes for itself; a single-file writer never replaces one of them in a run
#: folder, even with ``--force`` (``--force`` on the run's own command starts the run over).
RUN_RECORDS = frozenset(
    {
        "manifest.json",
        "config.yaml",
        "map.npz",
        "metrics.csv",
        "eval.json",
        "flight.json",
        "monte_carlo.json",
        "references.json",
        "summary.json",
        "cells.yaml",
        "results.csv",
    }
)


def _same_file(a: Path, b: Path) -> bool:
    """Whether two paths name one file (through links, ``.`` and ``..`` alike)."""
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


def refuse_overwrite(
    paths: list[Path] | tuple[Path, ...],
    force: bool,
    option: str = "--out",
    inputs: list[Path] | tuple[Path, ...] = (),
) -> None:
    """Single-file writers: refuse, before any work starts, a path that cannot be written, a
    record of a run, one of the command's ``inputs`` (even with ``force``: the input would be
    gone), or (unless ``force``) an existing file."""
    for path in paths:
        check_writable(path)
        for source in inputs:
            if _same_file(path, Path(source)):
                raise RunFolderError(
                    f"{option}: {path} is the input {source}, which writing it would replace; "
                    "choose another --out (--force does not replace an input)"
                )
        if path.is_dir():
            raise RunFolderError(f"{option} {path} is a folder; give a file name")
        if path.name in RUN_RECORDS and (path.parent / "manifest.json").is_file():
            raise RunFolderError(
                f"{option} {path} is a record of the run in {path.parent}; choose another name"
            )
    existing = [str(p) for p in paths if p.exists()]
    if existing and not force:
        raise RunFolderError(
            f"{option}: {', '.join(existing)} already exist(s); pass --force to replace, or "
            "choose another name"
        )


def check_run_folder(
    out: str | Path,
    config: dict[str, Any],
    *,
    kind: str,
    force: bool = False,
    resume: bool = False,
    grid: GridMap | None = None,
    resumable: bool = True,
) -> bool:
    """Every refusal of :func:`open_run_folder`, with nothing written: a command whose work
    comes before its first write (``fly``) checks here first and opens the folder after, so a
    refusal in between leaves ``out`` as it was. Returns True when ``out`` is a run to resume."""
    out = Path(out)
    if force and resume:
        raise RunFolderError("give --force (start over) or --resume (continue), not both")
    if out.exists() and not out.is_dir():
        raise RunFolderError(f"output path {out} exists and is not a folder")
    check_writable(out, folder=True)
    occupied = out.is_dir() and any(out.iterdir())
    if resume:
        if not occupied or not (out / "manifest.json").is_file():
            raise RunFolderError(f"--resume {out}: no run to resume there (no manifest.json)")
        manifest = read_manifest(out)
        if manifest.get("kind") != kind:
            raise RunFolderError(
                f"--resume {out}: that folder holds a {manifest.get('kind')!r} run, not {kind!r}"
            )
        recorded = manifest.get("versions", {})
        recorded = recorded.get("uavnav") if isinstance(recorded, dict) else None
        if recorded != __version__:
            raise RunFolderError(
                f"--resume {out}: written by uavnav {recorded}, this is {__version__}; "
                "start a new run"
            )
        if grid is not None and _started_digest(out, manifest) != map_digest(grid):
            started = manifest.get("map", {})
            name = started.get("name") if isinstance(started, dict) else None
            raise RunFolderError(
                f"--resume {out}: the run started on another map ({name!r}, digest "
                f"{str(_started_digest(out, manifest))[:12]}), not {grid.name!r} (digest "
                f"{map_digest(grid)[:12]}); resume with the same map or start a new folder"
            )
        saved = read_saved_config(out)
        if saved != json.loads(json.dumps(config)):
            diff = sorted(_diff_keys(saved, config))
            raise RunFolderError(
                f"--resume {out}: the config differs from the one the run started with "
                f"(keys {diff[:8]}); resume with the same options or start a new folder"
            )
        return True
    if occupied:
        if not force:
            hint = " or --resume to continue the run in it" if resumable else ""
            raise RunFolderError(
                f"output folder {out} already holds files; pass --force to overwrite it{hint}"
            )
        _check_clearable(out, kind)
    return False


def open_run_folder(
    out: str | Path,
    config: dict[str, Any],
    *,
    kind: str,
    force: bool = False,
    resume: bool = False,
    extra: dict[str, Any] | None = None,
    grid: GridMap | None = None,
    resumable: bool = True,
) -> bool:
    """Prepare ``out`` for a run of ``kind`` with resolved ``config`` (a plain dict).

    Returns True when resuming an existing run. Writes ``config.yaml`` and ``manifest.json``.
    With ``grid``, the manifest records the map's digest and a resume on another map is refused.
    ``resumable`` says whether the command has ``--resume`` (for the refusal's hint). The checks
    are :func:`check_run_folder`'s; a command refused after this call and before its work
    undoes it with :func:`kept_as_found`.
    """
    out = Path(out)
    resumed = check_run_folder(
        out, config, kind=kind, force=force, resume=resume, grid=grid, resumable=resumable
    )
    if resumed:
        return True
    if out.is_dir() and any(out.iterdir()):
        clear_run_folder(out, kind)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunFolderError(f"cannot create output folder {out}: {exc.strerror}") from None
    write_text(out / "config.yaml", yaml.safe_dump(json.loads(json.dumps(config)), sort_keys=False))
    manifest = {
        "kind": kind,
        "versions": versions(),
        "command": sys.argv,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        **(extra or {}),
    }
    if grid is not None:
        manifest["map_sha256"] = map_digest(grid)
    write_json(out / "manifest.json", manifest)
    return False


#: What a run writes when it opens its folder, before its work starts: all that
#: :func:`kept_as_found` takes back.
OPENING_RECORDS = frozenset({"config.yaml", "manifest.json", "map.npz", "references.json"})


@contextlib.contextmanager
def kept_as_found(out: str | Path) -> Iterator[None]:
    """A command refused (a :class:`~uavnav.errors.UavnavError`) after opening ``out`` and before
    its work wrote anything more takes back what the opening wrote, and the folder itself when
    it made it: ``out`` is as the command found it, so the corrected retry needs no --force.
    A folder that held files before (a resume, a --force) is left alone."""
    out = Path(out)
    found = out.is_dir()
    was_empty = found and not any(out.iterdir())
    made = out  # the outermost folder the opening would create, to take back
    while not made.parent.exists() and made.parent != made:
        made = made.parent
    try:
        yield
    except UavnavError:
        if (not found or was_empty) and out.is_dir():
            entries = list(out.iterdir())
            if all(p.is_file() and p.name in OPENING_RECORDS for p in entries):
                for entry in entries:
                    entry.unlink()
                folder = out
                while not found and folder != made.parent and not any(folder.iterdir()):
                    folder.rmdir()
                    folder = folder.parent
        raise


def _diff_keys(a: Any, b: Any, prefix: str = "") -> set[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        keys: set[str] = set()
        for k in set(a) | set(b):
            keys |= _diff_keys(a.get(k), b.get(k), f"{prefix}{k}.")
        return keys
    return set() if json.dumps(a) == json.dumps(b) else {prefix.rstrip(".")}
