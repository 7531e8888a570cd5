"""Held-out maps: random maps of seeds no training bank uses, or map files the user brings.

Maps are pure functions of ``(RandomMapConfig, seed)``; training banks take seeds below
:data:`HELD_OUT_SEED_BASE` and held-out sets take seeds from it on, so the two never meet.
"""

from __future__ import annotations

import glob
from pathlib import Path

from uavnav.config import merge, merged_into, parse_overrides
from uavnav.config.user_files import read_yaml
from uavnav.errors import ConfigError, MapError, UavnavError
from uavnav.maps.generate import RandomMapConfig, generate
from uavnav.maps.grid import GridMap

#: First seed of the held-out maps; training map seeds must stay below it.
HELD_OUT_SEED_BASE = 1_000_000


def held_out_distribution(
    spec: str | None,
    base: RandomMapConfig | None = None,
    overrides: list[str] | tuple[str, ...] = (),
) -> RandomMapConfig:
    """The held-out random-map distribution: ``base`` (by default the stock RandomMapConfig)
    ← a RandomMapConfig YAML ``spec`` (``--maps``) ← ``maps.KEY=VALUE`` ``overrides``
    (``--set``), validated — the same layers as every command's config.

    A YAML map spec with ``source: random`` is accepted too; its ``seed`` and ``name`` are
    ignored (held-out maps take their own seeds).
    """
    base = base or RandomMapConfig()
    data: dict = {}
    where = ""
    if spec is not None and spec.strip():
        path = Path(spec)
        if "=" in spec and not path.exists():
            raise MapError(
                f"--maps {spec!r}: --maps takes map files (a folder, a glob, a file) or a "
                "RandomMapConfig YAML; set random-map fields with --set, e.g. "
                "--set 'maps.shape=[20,20,10]' --set maps.density=0.2"
            )
        if path.suffix.lower() not in (".yaml", ".yml"):
            raise MapError(
                f"--maps {spec!r} must be a folder, a glob or a map file, or a RandomMapConfig "
                "YAML (.yaml/.yml)"
            )
        data = read_yaml(path)
        if data.get("source", "random") != "random":
            raise MapError(
                f"map spec {path}: held-out maps must be random (source: random), got "
                f"source {data.get('source')!r}"
            )
        data = {k: v for k, v in data.items() if k not in ("source", "seed", "name")}
        where = f"map spec {path}"
    if overrides:
        nested = parse_overrides(list(overrides))
        wrong = sorted(k for k in nested if k != "maps")
        if wrong or not isinstance(nested.get("maps"), dict):
            raise ConfigError(
                f"--set {' '.join(overrides)}: evaluate takes random-map fields only, as "
                f"maps.KEY=VALUE (e.g. maps.density=0.2); got {', '.join(wrong) or 'maps'}"
            )
        data = merge(data, nested["maps"])
        given = f"--set {' '.join(overrides)}"
        where = f"{where} with {given}" if where else given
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


def _looks_like_glob(spec: str) -> bool:
    return any(ch in spec for ch in "*?[") and "=" not in spec


def map_files(spec: str | None) -> list[Path] | None:
    """The map files ``--maps`` names — every file of a folder (hidden ones left out), the
    matches of a glob, or one file — sorted; None when ``spec`` is not map files (a YAML file
    with ``source: random`` or no ``source``, or a name :func:`held_out_distribution` refuses).
    An empty folder or a glob matching nothing is a MapError."""
    if spec is None or not spec.strip():
        return None
    path = Path(spec)
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.is_file() and not p.name.startswith("."))
        if not files:
            raise MapError(f"--maps {spec!r}: the folder holds no map files")
        return files
    if _looks_like_glob(spec):
        files = sorted(Path(p) for p in glob.glob(spec) if Path(p).is_file())
        if not files:
            raise MapError(f"--maps {spec!r}: the pattern matches no file")
        return files
    if path.is_file():
        if path.suffix.lower() in (".yaml", ".yml"):
            data = read_yaml(path)
            if data.get("source", "random") == "random":
                return None  # a distribution of random maps
        return [path]
    return None


def load_map_files(files: list[Path]) -> list[GridMap]:
    """Every file as a map (``load_map``), each with a reachable goal, all of one shape; a
    MapError names the file that is not a map, the unsolvable one, or the shapes that differ."""
    from uavnav.maps.sources import load_map

    grids = []
    for f in files:
        try:
            grid = load_map(f)
            grid.require_reachable()
        except UavnavError as exc:
            raise MapError(f"held-out map file {f}: {exc}") from None
        grids.append(grid)
    shapes: dict[tuple[int, ...], list[str]] = {}
    for f, g in zip(files, grids, strict=True):
        shapes.setdefault(tuple(g.shape), []).append(f.name)
    if len(shapes) > 1:
        listed = "; ".join(
            f"{list(s)}: {', '.join(n[:3])}{' …' if len(n) > 3 else ''}" for s, n in shapes.items()
        )
        raise MapError(
            f"held-out map files must share one grid shape (they are rolled out as one batch), "
            f"got {len(shapes)} shapes — {listed}; evaluate each shape's files separately"
        )
    return grids
