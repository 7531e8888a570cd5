"""One cell of a sweep: its record, whether it is finished, training it and reading its rows.

Both backends of :mod:`uavnav.jobs.sweep` train a cell with :func:`run_cell` and read it back
with :func:`cell_rows`, the local one in worker processes (:mod:`uavnav.workers`), the Ray one
in Tune trials (:mod:`uavnav.jobs.sweep_ray`), so every cell's files are the same either way.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavnav.learn.config import TrainConfig
from uavnav.maps.grid import GridMap
from uavnav.records.eval_file import read_eval


@dataclass(frozen=True)
class SweepCell:
    """One (variant, map, hyperparameters) point; all seeds of the sweep train in it."""

    name: str
    """Folder name under ``DIR/cells`` (unique, filesystem-safe)."""
    variant: str
    map_label: str
    map_spec: str
    params: tuple[tuple[str, Any], ...]
    """(dotted key, value) of each grid axis."""
    config: TrainConfig


def cell_done(folder: Path) -> bool:
    """A finished cell has its eval.json."""
    return (folder / "eval.json").is_file()


def run_cell(
    cell: SweepCell,
    grid: GridMap,
    folder: Path,
    progress: bool = False,
    report: Callable[[int], object] | None = None,
) -> None:
    """Train one cell (all seeds in one vmapped run), resuming a partial folder; ``report`` is
    called with the episodes done after every chunk."""
    from uavnav.jobs.train_run import train_run

    if cell_done(folder):
        return
    resume = (folder / "manifest.json").is_file() and (folder / "checkpoints").is_dir()
    train_run(
        grid,
        cell.config,
        folder,
        resume=resume,
        force=not resume,
        progress=progress,
        on_chunk=report,
    )


def cell_rows(cell: SweepCell, folder: Path) -> list[dict[str, Any]]:
    """The results rows of a finished cell, read back from its eval.json and metrics.csv."""
    evaluation = read_eval(folder / "eval.json")
    final: dict[int, float] = {}
    with open(folder / "metrics.csv", newline="") as handle:
        for row in csv.DictReader(handle):
            final[int(row["seed"])] = float(row["success_rate"])  # the last row of each seed wins
    rows = []
    for seed in evaluation.seeds:
        row: dict[str, Any] = {"cell": cell.name, "variant": cell.variant, "map": cell.map_label}
        row.update({k: v for k, v in cell.params})
        row.update(
            seed=seed.seed,
            final_success_rate=final[seed.seed],
            greedy_success=int(seed.success),
            greedy_steps=seed.steps,
            astar_steps=evaluation.astar_steps,
        )
        rows.append(row)
    return rows
