"""Sweeps: a grid over learners × maps × hyperparameters, every cell trained for several seeds.

A sweep YAML::

    variants: [dqn-er, proposed]          # learner presets
    seeds: [0, 1, 2]                      # trained together, under vmap, in each cell
    maps: [paper, maps/my.npz]            # preset names or map files (anything `load_map` reads)
    grid:                                 # dotted TrainConfig fields → values to try
      learner.learning_rate: [1e-3, 3e-4]
      learner.tiebreak_delta: [0.5, 1.0]
    episodes: 300
    set: [learner.buffer_size=4096]       # base overrides, as `--set` of `uavnav train`

Every cell (variant, map, one value per grid key) is one ``uavnav train`` run folder under
``DIR/cells/``; the seeds of a cell run in one vmapped run. The whole sweep is checked before any
training: unknown keys, empty axes, unreadable maps and every cell's config. A cell whose
folder already has ``eval.json`` is finished and skipped, so rerunning the command resumes; a cell
with a checkpoint but no ``eval.json`` resumes from it. ``DIR/results.csv`` has one row per
(cell, seed) and ``DIR/results.png`` plots greedy success per cell. With ``workers`` > 1 the
local backend trains that many cells at once, each in a worker process (:mod:`uavnav.workers`),
the costliest first; every cell's files are the same bits as with one worker.

With ``backend="ray"`` (the optional extra ``uavnav[ray]``) the same cells run as Ray Tune
trials; the Tune experiment lives in ``DIR/ray`` and is restored with ``Tuner.restore`` when the
sweep is run again after a crash. Results land in the same table.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

import yaml

from uavnav.config import load_config
from uavnav.config.convert import from_dict, to_dict
from uavnav.config.describe import field_default
from uavnav.config.user_files import read_yaml
from uavnav.errors import ConfigError, RunFolderError, UavnavError
from uavnav.io import write_text
from uavnav.learn.config import VARIANTS, TrainConfig, train_config
from uavnav.maps.grid import GridMap
from uavnav.records.eval_file import read_eval

#: Where a sweep's cells run: worker processes here, or Ray Tune trials (``uavnav[ray]``).
SweepBackend = Literal["local", "ray"]

RESULT_COLUMNS = (
    "cell",
    "variant",
    "map",
    "seed",
    "final_success_rate",
    "greedy_success",
    "greedy_steps",
    "astar_steps",
)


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


@dataclass(frozen=True)
class SweepConfig:
    """A sweep YAML (see the module docstring); ``variants``, ``seeds`` and ``maps`` are
    required."""

    variants: tuple[str, ...] = ()
    """Learner presets; each is a row of cells."""
    seeds: tuple[int, ...] = ()
    """Seeds trained together, under vmap, in every cell."""
    maps: tuple[str, ...] = ()
    """Preset names or map files (anything `uavnav train` reads)."""
    grid: dict[str, Any] = field(default_factory=dict)
    """Dotted TrainConfig fields → the values to try, e.g. {learner.learning_rate: [1e-3, 3e-4]}."""
    episodes: int = field_default(TrainConfig, "episodes")
    """Training episodes per seed in every cell."""
    set: tuple[str, ...] = ()
    """key=value overrides of every cell, as `uavnav train --set` takes them (the sweep
    command's --set adds to them)."""

    @classmethod
    def resolve_config(cls, data: dict[str, Any]) -> dict[str, Any]:
        """Refuse a ``set`` that is not a list before the coercion splits it at commas."""
        listed = data.get("set")
        if listed is not None and not isinstance(listed, (list, tuple)):
            raise ConfigError(f"set must be a list of key=value strings, got {listed!r}")
        return data

    def __post_init__(self) -> None:
        for name in ("variants", "seeds", "maps"):
            if not getattr(self, name):
                raise ConfigError(f"{name} must be a non-empty list; give at least one")
        unknown = [v for v in self.variants if v not in VARIANTS]
        if unknown:
            raise ConfigError(f"unknown variant {unknown[0]!r} in variants; {sorted(VARIANTS)}")
        if any(s < 0 for s in self.seeds):
            raise ConfigError(f"seeds must be non-negative integers, got {list(self.seeds)}")
        if len(set(self.seeds)) != len(self.seeds):
            raise ConfigError(f"seeds must be distinct, got {list(self.seeds)}")
        axes = {}
        for key, values in self.grid.items():
            if not isinstance(values, (list, tuple)) or not values:
                raise ConfigError(f"grid.{key} must be a non-empty list, got {values!r}")
            if key in ("variant", "seeds", "episodes"):
                raise ConfigError(f"grid.{key} is an axis of its own; use the {key} key")
            axes[key] = tuple(values)
        object.__setattr__(self, "grid", axes)
        if self.episodes < 1:
            raise ConfigError(f"episodes must be an integer ≥ 1, got {self.episodes!r}")


def parse_sweep(data: dict[str, Any], where: str = "sweep config") -> SweepConfig:
    """Check a sweep mapping's keys and axes (not yet the maps or the cells' configs); an
    error names ``where``."""
    try:
        return from_dict(SweepConfig, data)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def load_sweep(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> SweepConfig:
    """The sweep file ``path`` (:func:`~uavnav.config.load_config`) with ``overrides`` (the
    command's --set) appended to its ``set`` list: every cell gets them."""
    where = f"sweep config {path}"
    given: dict[str, Any] = {}
    if overrides:
        listed = read_yaml(path).get("set") or []
        given["set"] = [*(listed if isinstance(listed, list) else [listed]), *overrides]
    try:
        return load_config(SweepConfig, path, given=given)
    except ConfigError as exc:
        if str(exc).startswith("config file"):
            raise
        raise ConfigError(f"{where}: {exc}") from None


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", text).strip("_") or "x"


def _format_value(value: Any) -> str:
    return json.dumps(value) if not isinstance(value, str) else value


def sweep_cells(sweep: SweepConfig) -> tuple[list[SweepCell], dict[str, GridMap]]:
    """Every cell with its validated TrainConfig, and the maps by label; errors before work."""
    from uavnav.maps.sources import load_map

    grids: dict[str, GridMap] = {}
    specs: dict[str, str] = {}
    for spec in sweep.maps:
        grid = load_map(spec)
        grid.require_reachable()
        label = _slug(Path(spec).stem if Path(spec).suffix else spec)
        if label in grids:
            raise ConfigError(f"maps {specs[label]!r} and {spec!r} share the label {label!r}")
        grids[label], specs[label] = grid, spec
    keys = list(sweep.grid)
    cells = []
    for variant, label, values in itertools.product(
        sweep.variants, grids, itertools.product(*sweep.grid.values())
    ):
        params = tuple(zip(keys, values, strict=True))
        extra = [f"{k}={_format_value(v)}" for k, v in params]
        try:
            cfg = train_config(
                variant,
                overrides=[*sweep.set, *extra],
                episodes=sweep.episodes,
                seeds=list(sweep.seeds),
            )
        except UavnavError as exc:
            raise ConfigError(f"sweep cell {variant}/{label} {dict(params)}: {exc}") from None
        name = "__".join(
            [
                _slug(variant),
                label,
                *(f"{_slug(k.split('.')[-1])}={_slug(str(v))}" for k, v in params),
            ]
        )
        cells.append(SweepCell(name, variant, label, specs[label], params, cfg))
    return cells, grids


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
    from uavnav.train_run import train_run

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


def run_cells_in_workers(
    cells: list[SweepCell],
    grids: dict[str, GridMap],
    cells_dir: Path,
    workers: int,
    *,
    progress: bool,
) -> None:
    """Train the unfinished cells in ``workers`` processes, the costliest first."""
    from uavnav.compare import training_cost
    from uavnav.workers import Job, run_jobs

    jobs = [
        Job(
            key=cell.name,
            run=run_cell,
            args=(cell, grids[cell.map_label], cells_dir / cell.name),
            # episodes grow with the map's linear size (assumed)
            cost=training_cost(cell.config) * grids[cell.map_label].occupancy.size ** (1 / 3),
            total=cell.config.episodes,
        )
        for cell in cells
        if not cell_done(cells_dir / cell.name)
    ]
    run_jobs(jobs, workers, progress=progress, desc="cells")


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


def write_results(out: Path, sweep: SweepConfig, rows: list[dict[str, Any]]) -> Path:
    """``results.csv``: one row per (cell, seed); grid keys are columns between map and seed."""
    keys = list(sweep.grid)
    columns = [*RESULT_COLUMNS[:3], *keys, *RESULT_COLUMNS[3:]]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return write_text(out / "results.csv", buf.getvalue())


def _open_sweep_folder(out: Path, sweep: SweepConfig, force: bool) -> None:
    from uavnav.runs import open_run_folder

    existing = (out / "manifest.json").is_file()
    if existing and not force:
        manifest = json.loads((out / "manifest.json").read_text())
        if manifest.get("kind") != "sweep":
            raise RunFolderError(f"{out} holds a {manifest.get('kind')!r} run, not a sweep")
    open_run_folder(out, to_dict(sweep), kind="sweep", force=force, resume=existing and not force)


def run_sweep(
    sweep: SweepConfig,
    out: str | Path,
    *,
    backend: SweepBackend = "local",
    address: str | None = None,
    force: bool = False,
    progress: bool = False,
    workers: int = 1,
) -> list[dict[str, Any]]:
    """Run every unfinished cell, then write ``results.csv`` and ``results.png``; return the rows.

    Rerunning with the same sweep resumes (finished cells are skipped); another sweep in the same
    folder is refused unless ``force``. ``workers`` (local backend): cells trained at once, each
    in a process of its own; 1 trains them in turn in this process.
    """
    from uavnav.workers import check_workers

    if backend not in get_args(SweepBackend):
        raise ConfigError(f"backend must be one of {list(get_args(SweepBackend))}, got {backend!r}")
    if address is not None and backend != "ray":
        raise ConfigError("--address only applies to --backend ray")
    check_workers(workers)
    cells, grids = sweep_cells(sweep)
    out = Path(out)
    _open_sweep_folder(out, sweep, force)
    write_text(
        out / "cells.yaml", yaml.safe_dump([_cell_record(c) for c in cells], sort_keys=False)
    )
    cells_dir = out / "cells"
    if backend == "ray":
        from uavnav.sweep_ray import run_ray

        run_ray(cells, grids, out, address)
    else:
        if workers > 1 and sum(not cell_done(cells_dir / c.name) for c in cells) > 1:
            run_cells_in_workers(cells, grids, cells_dir, workers, progress=progress)
        for cell in cells:  # with workers, every cell is done by now and this only checks
            run_cell(cell, grids[cell.map_label], cells_dir / cell.name, progress=progress)
    rows = [row for cell in cells for row in cell_rows(cell, cells_dir / cell.name)]
    from uavnav.report.sweep_figure import plot_results

    write_results(out, sweep, rows)
    plot_results(out, rows)
    return rows


def _cell_record(cell: SweepCell) -> dict[str, Any]:
    return {
        "name": cell.name,
        "variant": cell.variant,
        "map": cell.map_spec,
        "params": {k: v for k, v in cell.params},
        "config": to_dict(cell.config),
    }
