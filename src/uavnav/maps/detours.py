"""Detour maps: obstacles that defeat "step to the valid neighbour nearest the goal".

On maps where a monotone path exists that rule alone already flies A*'s optimum, so they cannot
tell a learner from the rule. The maps here put a cul-de-sac or a wall between start and goal,
so the rule walks in and oscillates at the bottom while A* goes around:

- ``cup``: a U-shaped wall, full height, its opening facing the start;
- ``lid``: a U-shaped wall lower than the grid with a lid over its inside, so the agent can
  neither fly out of the top of the cup nor over it without first backing out;
- ``gap1`` / ``gap2``: a wall across the whole grid with one or two gaps away from the
  start–goal line.

:func:`detour_family` draws such maps from a seed and keeps a map only if A* reaches the goal
and :func:`rule_arrives` says the rule does not, so every map it returns is a detour map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavnav.errors import MapError
from uavnav.maps.grid import MOVES, GridMap

#: The kinds of detour the family draws.
KINDS = ("cup", "lid", "gap1", "gap2")

#: Grid shapes (rows, cols, altitudes) the family draws from (small, so a learner trains fast).
SHAPES = ((12, 13, 4), (14, 13, 4), (12, 15, 5))


def rule_arrives(grid: GridMap, max_steps: int = 100) -> bool:
    """Whether the learning-free rule reaches the goal from the start within ``max_steps``.

    The rule: of the six moves, take the one into a free in-grid cell nearest the goal
    (Euclidean), ties to the lowest action index; with none valid, action 0 (the argmax of zero
    Q-values). It is memoryless and deterministic, so a revisited cell means it loops forever.
    """
    occ, goal = grid.occupancy, np.asarray(grid.goal)
    shape = np.asarray(grid.shape)
    position = np.asarray(grid.start)
    seen = {tuple(position)}
    for _ in range(max_steps):
        cells = position + MOVES
        inside = np.all((cells >= 0) & (cells < shape), axis=1)
        clipped = np.clip(cells, 0, shape - 1)
        valid = inside & ~occ[tuple(clipped.T)]
        if not valid.any():
            return False  # action 0 leaves the grid (stays) or hits an obstacle: never arrives
        distance = np.where(valid, np.linalg.norm(cells - goal, axis=1), np.inf)
        position = cells[int(np.argmin(distance))]
        if tuple(position) == tuple(goal):
            return True
        if tuple(position) in seen:
            return False
        seen.add(tuple(position))
    return False


def cup_occupancy(
    shape: tuple[int, int, int],
    rows: tuple[int, int],
    cols: tuple[int, int],
    height: int | None = None,
    lid: bool = False,
) -> np.ndarray:
    """A U wall opening towards row 0: sides at cols ``cols[0]`` and ``cols[1] - 1`` over rows
    ``rows[0]:rows[1]``, bottom at row ``rows[1] - 1``; ``height`` cells tall (default: all),
    with ``lid`` a ceiling at altitude ``height`` over the cup."""
    occ = np.zeros(shape, dtype=bool)
    (r0, r1), (c0, c1) = rows, cols
    h = shape[2] if height is None else height
    occ[r0:r1, c0, :h] = True
    occ[r0:r1, c1 - 1, :h] = True
    occ[r1 - 1, c0:c1, :h] = True
    if lid:
        occ[r0:r1, c0:c1, h] = True
    return occ


def wall_occupancy(
    shape: tuple[int, int, int], row: int, gaps: list[tuple[int, int]]
) -> np.ndarray:
    """A full wall at ``row`` with one-cell holes at the (col, altitude) pairs ``gaps``."""
    occ = np.zeros(shape, dtype=bool)
    occ[row] = True
    for c, a in gaps:
        occ[row, c, a] = False
    return occ


#: The bundled preset: a full-height cup 9 cells wide (A* 19 steps around it).
DETOUR_SHAPE = (12, 13, 4)
DETOUR_CUP = {"rows": (3, 9), "cols": (2, 11)}
DETOUR_START, DETOUR_GOAL = (1, 6, 1), (10, 6, 1)


def detour() -> GridMap:
    """The ``detour`` preset: a full-height cup facing the start; the rule never arrives."""
    occ = cup_occupancy(DETOUR_SHAPE, **DETOUR_CUP)  # type: ignore[arg-type]
    return GridMap(occ, start=DETOUR_START, goal=DETOUR_GOAL, name="detour")


@dataclass(frozen=True)
class _Draw:
    """One candidate map's numbers."""

    shape: tuple[int, int, int]
    start: tuple[int, int, int]
    goal: tuple[int, int, int]


def _draw_endpoints(rng: np.random.Generator, shape: tuple[int, int, int]) -> _Draw:
    rows, cols, alts = shape
    centre = cols // 2 + int(rng.integers(-1, 2))
    altitude = int(rng.integers(0, alts))
    start = (int(rng.integers(0, 2)), centre, altitude)
    goal = (rows - 1 - int(rng.integers(0, 2)), centre + int(rng.integers(-1, 2)), altitude)
    return _Draw(shape, start, goal)


def _candidate(kind: str, rng: np.random.Generator) -> GridMap:
    shape = SHAPES[int(rng.integers(len(SHAPES)))]
    d = _draw_endpoints(rng, shape)
    rows, cols, alts = shape
    if kind in ("cup", "lid"):
        half = int(rng.integers(3, cols // 2))  # half width of the cup, at least 3
        c0, c1 = max(1, d.start[1] - half), min(cols - 1, d.start[1] + half + 1)
        r0 = int(rng.integers(2, 4))
        r1 = int(rng.integers(r0 + 4, rows - 2))
        if kind == "cup":
            occ = cup_occupancy(shape, (r0, r1), (c0, c1))
        else:
            height = int(rng.integers(2, alts))
            occ = cup_occupancy(shape, (r0, r1), (c0, c1), height=height, lid=True)
            d = _Draw(shape, (d.start[0], d.start[1], 0), (d.goal[0], d.goal[1], 0))
    else:
        row = int(rng.integers(rows // 2 - 1, rows // 2 + 2))
        n_gaps = 1 if kind == "gap1" else 2
        gaps = []
        for side in rng.permutation([-1, 1])[:n_gaps]:
            offset = int(rng.integers(4, cols // 2 + 1))
            c = int(np.clip(d.start[1] + side * offset, 0, cols - 1))
            gaps.append((c, int(rng.integers(0, alts))))
        occ = wall_occupancy(shape, row, gaps)
    occ[d.start] = occ[d.goal] = False
    return GridMap(occ, start=d.start, goal=d.goal, name=kind)


def detour_map(kind: str, seed: int, max_steps: int = 100, tries: int = 200) -> GridMap:
    """One detour map of ``kind`` drawn from ``seed``: A* reaches the goal, the rule does not."""
    if kind not in KINDS:
        raise MapError(f"unknown detour kind {kind!r}; available: {list(KINDS)}")
    rng = np.random.default_rng(seed)
    for _ in range(tries):
        grid = _candidate(kind, rng)
        if grid.reachable()[grid.goal] and not rule_arrives(grid, max_steps):
            return grid.replace(name=f"detour-{kind}-{seed}")
    raise MapError(f"no {kind} detour map found for seed {seed} in {tries} draws")


def detour_family(seed: int = 0, per_kind: int = 2, max_steps: int = 100) -> list[GridMap]:
    """``per_kind`` maps of every kind in :data:`KINDS`, drawn from ``seed``."""
    return [
        detour_map(kind, seed * 1000 + 10 * k + i, max_steps)
        for k, kind in enumerate(KINDS)
        for i in range(per_kind)
    ]
