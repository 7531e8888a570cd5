"""A sweep's cells as Ray Tune trials (``uavnav sweep --backend ray``, the extra ``uavnav[ray]``).

One trial per unfinished cell; the Tune experiment lives in ``DIR/ray`` and is restored with
``Tuner.restore`` when the sweep is run again after a crash. Each trial trains its cell with
:func:`uavnav.jobs.sweep_cell.run_cell`, so the files are those of the local backend.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from uavnav.errors import ConfigError, RunFolderError
from uavnav.jobs.sweep_cell import SweepCell, cell_done
from uavnav.maps.grid import GridMap


def ray_available() -> bool:
    """Whether the optional extra ``uavnav[ray]`` (Ray Tune) is installed."""
    try:
        import ray  # noqa: F401
        from ray import tune  # noqa: F401
    except ImportError:
        return False
    return True


def run_ray(
    cells: list[SweepCell], grids: dict[str, GridMap], out: Path, address: str | None
) -> None:
    """Run the unfinished cells as Ray Tune trials (one trial per cell, restorable)."""
    if not ray_available():
        raise ConfigError(
            "--backend ray needs the optional extra: pip install 'uavnav[ray]' (ray[tune])"
        )
    import ray
    from ray import tune

    todo = [c for c in cells if not cell_done(out / "cells" / c.name)]
    if not todo:
        return
    # Every cell, not only the unfinished ones: a restored experiment reruns the trials that
    # were running at the crash, whose cells may have finished on disk (run_cell then returns).
    by_name = {c.name: c for c in cells}
    cells_dir = (out / "cells").resolve()
    map_files = {}
    for label, grid in grids.items():
        map_files[label] = str(grid.save(out / "maps" / f"{label}.npz").resolve())

    def trainable(config: dict[str, Any]) -> dict[str, Any]:
        from uavnav.jobs.sweep_cell import cell_rows, run_cell

        cell = by_name[config["cell"]]
        grid = GridMap.load(map_files[cell.map_label], name=cell.map_label)
        folder = cells_dir / cell.name
        run_cell(cell, grid, folder)
        rows = cell_rows(cell, folder)
        return {
            "greedy_success": sum(r["greedy_success"] for r in rows) / len(rows),
            "final_success_rate": sum(r["final_success_rate"] for r in rows) / len(rows),
        }

    started_here = not ray.is_initialized()
    if started_here:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    try:
        storage = str(out.resolve())
        path = out.resolve() / "ray"
        if path.is_dir() and tune.Tuner.can_restore(str(path)):
            tuner = tune.Tuner.restore(str(path), trainable=trainable, resume_errored=True)
        else:
            tuner = tune.Tuner(
                trainable,
                param_space={"cell": tune.grid_search([c.name for c in todo])},
                run_config=tune.RunConfig(name="ray", storage_path=storage, verbose=0),
            )
        results = tuner.fit()
        errors = [r.error for r in results if r.error is not None]
        if errors:
            raise RunFolderError(f"{len(errors)} Ray trial(s) failed; first: {errors[0]}")
    finally:
        if started_here:
            ray.shutdown()
