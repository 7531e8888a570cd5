"""Held-out maps: random maps of seeds no training bank uses, or map files the user brings.

Maps are pure functions of ``(RandomMapConfig, seed)``; training banks take seeds below
:data:`HELD_OUT_SEED_BASE` and held-out sets take seeds from it on, so the two never meet.
"""

from __future__ import annotations

import glob
from pathlib import Path

from uavnav.config import merged_into, parse_overrides
from uavnav.config.user_files import read_yaml
from uavnav.errors import ConfigError, MapError, UavnavError
from uavnav.maps.generate import RandomMapConfig, generate
from uavnav.maps.grid import GridMap

#: First seed of the held-out maps; training map seeds must stay below it.
HELD_OUT_SEED_BASE = 1_000_000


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


def _looks_like_glob(spec: str) -> bool:
    return any(ch in spec for ch in "*?[") and "=" not in spec


def map_files(spec: str | None) -> list[Path] | None:
    """The map files ``--maps`` names — every file of a folder (hidden ones left out), the
    matches of a glob, or one file — sorted; None when ``spec`` is a random-map spec instead
    (``key=value`` overrides, or a YAML file with ``source: random`` or no ``source``).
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
