"""Seeded random maps: columns rising from the ground, floating boxes and single voxels.

A map is a pure function of ``(RandomMapConfig, seed)``: the same pair always gives the same grid,
so a bank of training maps is described by its config and its seeds alone.

How one map is built (one *try*):

1. **Columns** (buildings) of random footprint and height stand on altitude 0 until their share of
   the obstacle budget ``round(density · cells)`` is filled; then **boxes** of random size float
   anywhere until theirs is; the rest of the budget is filled with **single voxels** drawn without
   replacement among the free cells, so the density lands on the target (shapes may overshoot by
   at most the part of the last one that did not overlap).
2. A given start or goal is kept free (it is cleared before the voxels are drawn). A start that is
   not given is drawn uniformly among the free cells; a goal that is not given is drawn uniformly
   among the free cells **6-connected to the start** that lie at least
   ``min_distance_fraction`` × the grid diagonal away from it.
3. The try succeeds when the goal is reachable from the start (6-connected flood fill).

Up to ``max_tries`` tries are made with one random stream. If none succeeds, the last layout is
kept and a 6-connected **corridor** is carved: the lattice path that follows the straight segment
from start to goal (one axis step at a time) is cleared. With ``carve=False`` an
:class:`~uavnav.errors.UnreachableGoalError` is raised instead.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from uavnav.errors import ConfigError, MapError, UnreachableGoalError
from uavnav.maps.checks import check_size
from uavnav.maps.grid import Cell, GridMap
from uavnav.maps.structures import check_structures, draw_structure

_SIX = ndimage.generate_binary_structure(3, 1)


#: Most random layouts one map may try: each costs a breadth-first search, so a larger bound
#: only turns an unreachable configuration into a long wait.
MAX_TRIES = 10_000


@dataclass(frozen=True)
class RandomMapConfig:
    """What a random map looks like; every field is validated on construction."""

    shape: tuple[int, int, int] = (20, 20, 10)
    """Grid size (rows, cols, altitudes), in cells."""
    density: float = 0.2
    """Target fraction of cells that are obstacles, in [0, 0.6]."""
    column_weight: float = 0.4
    """Share of the obstacle budget built as columns standing on the ground (relative weight)."""
    box_weight: float = 0.4
    """Share of the obstacle budget built as floating boxes (relative weight)."""
    voxel_weight: float = 0.2
    """Share of the obstacle budget built as single voxels (relative weight); voxels also fill
    whatever the columns and boxes left of the budget."""
    column_footprint_min: tuple[int, int] = (1, 1)
    """Smallest column footprint (rows, cols), cells."""
    column_footprint_max: tuple[int, int] = (3, 3)
    """Largest column footprint (rows, cols), cells; clipped to the grid."""
    column_height_min: int = 1
    """Lowest column, cells."""
    column_height_max: int | None = None
    """Tallest column, cells; None: the grid's full altitude."""
    box_size_min: tuple[int, int, int] = (1, 1, 1)
    """Smallest box (rows, cols, altitudes), cells."""
    box_size_max: tuple[int, int, int] = (4, 4, 3)
    """Largest box (rows, cols, altitudes), cells; clipped to the grid."""
    start: tuple[int, int, int] | None = None
    """Start cell; None: drawn among the free cells."""
    goal: tuple[int, int, int] | None = None
    """Goal cell; None: drawn among the free cells reachable from the start."""
    min_distance_fraction: float = 0.5
    """Least straight-line start–goal distance of drawn cells, as a fraction of the grid
    diagonal, in [0, 1]."""
    max_tries: int = 20
    """Obstacle layouts drawn before giving up on a naturally reachable goal (≥ 1)."""
    carve: bool = True
    """After ``max_tries`` failed tries, carve a corridor (True) or raise (False)."""
    structures: tuple[str, ...] = ()
    """Detour structures (:data:`uavnav.maps.structures.KINDS`: cup, lid, gap1, gap2, corridor)
    a map may be built around: one kind drawn uniformly per map, its start and goal on either
    side of it, the clutter above drawn around them (empty: plain random maps)."""
    structure_prob: float = 1.0
    """Share of maps that get a structure when ``structures`` is not empty, in [0, 1]."""

    def __post_init__(self) -> None:
        shape = tuple(self.shape)
        if len(shape) != 3 or any(int(s) != s or s < 1 for s in shape):
            raise ConfigError(f"shape must be 3 positive integers, got {self.shape!r}")
        if math.prod(shape) < 2:
            raise ConfigError(f"shape {shape} has fewer than 2 cells (start and goal)")
        try:
            check_size(shape, "random map")
        except MapError as exc:
            raise ConfigError(f"shape: {exc}") from None
        if not (math.isfinite(self.density) and 0.0 <= self.density <= 0.6):
            raise ConfigError(f"density must be in [0, 0.6], got {self.density}")
        weights = (self.column_weight, self.box_weight, self.voxel_weight)
        for name, w in zip(("column_weight", "box_weight", "voxel_weight"), weights, strict=True):
            if not (math.isfinite(w) and w >= 0):
                raise ConfigError(f"{name} must be a non-negative number, got {w}")
        if sum(weights) <= 0:
            raise ConfigError(
                "column_weight, box_weight and voxel_weight are all 0; one must be >0"
            )
        self._check_range(
            "column_footprint", self.column_footprint_min, self.column_footprint_max, shape[:2]
        )
        self._check_range("box_size", self.box_size_min, self.box_size_max, shape)
        top = shape[2] if self.column_height_max is None else self.column_height_max
        self._check_range("column_height", (self.column_height_min,), (top,), shape[2:])
        for label in ("start", "goal"):
            cell = getattr(self, label)
            if cell is None:
                continue
            if len(cell) != 3 or not all(0 <= int(cell[i]) < shape[i] for i in range(3)):
                raise ConfigError(f"{label} {tuple(cell)} is outside the grid of shape {shape}")
        if (
            self.start is not None
            and self.goal is not None
            and tuple(self.start) == tuple(self.goal)
        ):
            raise ConfigError(f"start and goal are the same cell {tuple(self.start)}")
        check_structures(tuple(self.structures), shape)  # type: ignore[arg-type]
        if not (math.isfinite(self.structure_prob) and 0.0 <= self.structure_prob <= 1.0):
            raise ConfigError(f"structure_prob must be in [0, 1], got {self.structure_prob}")
        if self.structures and (self.start is not None or self.goal is not None):
            raise ConfigError(
                "structures place the start and goal on either side of the structure; leave "
                "start and goal unset (null) with structures"
            )
        if not (0.0 <= self.min_distance_fraction <= 1.0):
            raise ConfigError(
                f"min_distance_fraction must be in [0, 1], got {self.min_distance_fraction}"
            )
        if int(self.max_tries) != self.max_tries or not 1 <= self.max_tries <= MAX_TRIES:
            raise ConfigError(
                f"max_tries must be an integer in 1..{MAX_TRIES}, got {self.max_tries} (past a "
                "few hundred layouts, lower the density or set carve=true)"
            )

    @staticmethod
    def _check_range(
        name: str, low: tuple[int, ...], high: tuple[int, ...], shape: tuple[int, ...]
    ) -> None:
        suffix = "" if len(low) == 1 else "[{i}]"
        for i, (lo, hi, size) in enumerate(zip(low, high, shape, strict=True)):
            where = suffix.format(i=i)
            if int(lo) != lo or lo < 1:
                raise ConfigError(f"{name}_min{where} must be an integer ≥ 1, got {lo}")
            if int(hi) != hi or hi < lo:
                raise ConfigError(f"{name}_max{where} must be an integer ≥ {name}_min, got {hi}")
            if lo > size:
                raise ConfigError(
                    f"{name}_min{where} = {lo} does not fit the grid's {size} cells on that axis"
                )

    @property
    def min_distance(self) -> float:
        """Least start–goal distance for drawn cells, in cells."""
        diagonal = math.sqrt(sum((s - 1) ** 2 for s in self.shape))
        return self.min_distance_fraction * diagonal


def _fill_shapes(
    occ: np.ndarray,
    count: int,
    target: int,
    size_range: tuple[np.ndarray, np.ndarray],
    on_ground: bool,
    rng: np.random.Generator,
) -> int:
    """Paint random boxes (sizes in ``size_range``, inclusive) until ``target`` cells are set.

    Boxes are drawn in batches, one random call per batch, so a map costs a few vector draws
    and one slice assignment per shape; ``on_ground`` puts every box at altitude 0 (a column).
    """
    shape = np.array(occ.shape)
    lo, hi = size_range
    batch = 32
    budget = 50 * max(target - count, 0) + 50  # every shape has a chance of adding a cell
    while count < target and budget > 0:
        sizes = rng.integers(lo, hi + 1, size=(batch, 3))
        corners = (rng.random((batch, 3)) * (shape - sizes + 1)).astype(np.int64)
        if on_ground:
            corners[:, 2] = 0
        for (r0, c0, a0), (dr, dc, da) in zip(corners.tolist(), sizes.tolist(), strict=True):
            region = occ[r0 : r0 + dr, c0 : c0 + dc, a0 : a0 + da]
            count += dr * dc * da - int(np.count_nonzero(region))
            region[...] = True
            budget -= 1
            if count >= target or budget <= 0:
                break
    return count


def _obstacles(cfg: RandomMapConfig, rng: np.random.Generator, keep_free: list[Cell]) -> np.ndarray:
    shape = np.array(cfg.shape)
    occ = np.zeros(cfg.shape, dtype=bool)
    target = round(cfg.density * occ.size)
    total = cfg.column_weight + cfg.box_weight + cfg.voxel_weight
    top = cfg.shape[2] if cfg.column_height_max is None else cfg.column_height_max
    columns = (
        np.array([*cfg.column_footprint_min, cfg.column_height_min]),
        np.minimum([*cfg.column_footprint_max, top], shape),
    )
    boxes = (np.array(cfg.box_size_min), np.minimum(cfg.box_size_max, shape))
    count = _fill_shapes(occ, 0, round(target * cfg.column_weight / total), columns, True, rng)
    box_target = round(target * (cfg.column_weight + cfg.box_weight) / total)
    count = _fill_shapes(occ, count, box_target, boxes, False, rng)
    for cell in keep_free:
        count -= int(occ[cell])
        occ[cell] = False
    missing = target - count
    if missing > 0:
        flat = occ.reshape(-1)
        free = np.flatnonzero(~flat)
        if keep_free:
            kept = np.ravel_multi_index(np.array(keep_free).T, cfg.shape)
            free = np.setdiff1d(free, kept, assume_unique=True)
        flat[rng.choice(free, size=min(missing, free.size), replace=False)] = True
    return occ


def _component(occ: np.ndarray, cell: Cell) -> np.ndarray:
    labels, _ = ndimage.label(~occ, structure=_SIX)
    return labels == labels[cell]


def _draw_cell(mask: np.ndarray, rng: np.random.Generator) -> Cell | None:
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return None
    flat = int(idx[rng.integers(idx.size)])
    return tuple(int(v) for v in np.unravel_index(flat, mask.shape))  # type: ignore[return-value]


def _squared_distance(shape: tuple[int, int, int], cell: Cell) -> np.ndarray:
    """Squared Euclidean distance (cells²) of every cell of the grid to ``cell``."""
    grids = np.ogrid[: shape[0], : shape[1], : shape[2]]
    return sum((g - c) ** 2 for g, c in zip(grids, cell, strict=True))  # type: ignore[return-value]


def _far_from(shape: tuple[int, int, int], cell: Cell, distance: float) -> np.ndarray:
    """bool mask of the cells at least ``distance`` (cells) from ``cell``, ``cell`` excluded."""
    sq = _squared_distance(shape, cell)
    return (sq >= distance**2) & (sq > 0)


def corridor(start: Cell, goal: Cell) -> list[Cell]:
    """The 6-connected lattice path from ``start`` to ``goal`` that hugs the straight segment.

    Each step moves one cell along the axis whose progress lags most behind the straight line,
    so the path has ``|Δr| + |Δc| + |Δa|`` steps and stays within one cell of the segment.
    """
    s, g = np.array(start), np.array(goal)
    delta = np.abs(g - s)
    sign = np.sign(g - s)
    done = np.zeros(3, dtype=np.int64)
    cells = [tuple(int(v) for v in s)]
    for _ in range(int(delta.sum())):
        lag = np.where(delta > done, (done + 0.5) / np.maximum(delta, 1), np.inf)
        axis = int(np.argmin(lag))
        done[axis] += 1
        cells.append(tuple(int(v) for v in s + sign * done))
    return cells  # type: ignore[return-value]


def generate(cfg: RandomMapConfig, seed: int) -> GridMap:
    """A random map whose goal is reachable from its start (see the module docstring)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    if cfg.structures and rng.random() < cfg.structure_prob:
        return _structured(cfg, rng, int(seed))
    given = [tuple(int(v) for v in c) for c in (cfg.start, cfg.goal) if c is not None]
    far = cfg.min_distance
    occ, start, goal = None, None, None
    for _ in range(cfg.max_tries):
        occ = _obstacles(cfg, rng, given)  # type: ignore[arg-type]
        start = tuple(cfg.start) if cfg.start is not None else _draw_cell(~occ, rng)
        if start is None:
            continue
        reach = _component(occ, start)  # type: ignore[arg-type]
        if cfg.goal is not None:
            goal = tuple(cfg.goal)
            if reach[goal]:
                break
            continue
        goal = _draw_cell(reach & _far_from(cfg.shape, start, far), rng)  # type: ignore[arg-type]
        if goal is not None:
            break
    else:
        if not cfg.carve:
            raise UnreachableGoalError(
                f"no reachable goal in {cfg.max_tries} random layouts (seed {seed}, density "
                f"{cfg.density}); raise max_tries, lower density or set carve=true"
            )
        if start is None:  # only when the grid is full, which density ≤ 0.6 rules out
            start = _draw_cell(np.ones(cfg.shape, dtype=bool), rng)
        if cfg.goal is None:
            goal = _draw_cell(_far_from(cfg.shape, start, far), rng)  # type: ignore[arg-type]
            if goal is None:  # no cell is that far: take the farthest one
                sq = _squared_distance(cfg.shape, start)  # type: ignore[arg-type]
                goal = tuple(int(v) for v in np.unravel_index(int(np.argmax(sq)), cfg.shape))
        for cell in corridor(start, goal):  # type: ignore[arg-type]
            occ[cell] = False
    return GridMap(occ, start=start, goal=goal, name=f"random-{seed}")  # type: ignore[arg-type]


def _structured(cfg: RandomMapConfig, rng: np.random.Generator, seed: int) -> GridMap:
    """A map built around one drawn structure, with clutter that keeps the goal reachable (after
    ``max_tries`` failed layouts, the structure alone, which always is)."""
    kind = cfg.structures[int(rng.integers(len(cfg.structures)))]
    walls, start, goal = draw_structure(kind, cfg.shape, rng)  # type: ignore[arg-type]
    occ = walls
    for _ in range(cfg.max_tries):
        cluttered = _obstacles(cfg, rng, [start, goal]) | walls
        cluttered[start] = cluttered[goal] = False
        if _component(cluttered, start)[goal]:
            occ = cluttered
            break
    return GridMap(occ, start=start, goal=goal, name=f"random-{kind}-{seed}")


def generate_many(cfg: RandomMapConfig, seeds: Iterable[int]) -> list[GridMap]:
    """One map per seed, in order (a training bank); each map depends on its seed only."""
    return [generate(cfg, seed) for seed in seeds]
