"""``uavnav fly``: fly a planned or learned path on the quadrotor model and write a run folder."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any, get_args

import typer

from uavnav.cli import options
from uavnav.config import load_config
from uavnav.errors import ConfigError
from uavnav.plan.config import PlannerName
from uavnav.plan.navigators import REFERENCE_NAMES
from uavnav.records.flight_file import FlightRecord
from uavnav.records.navigate_file import NavigateFile, write_navigate
from uavnav.run_folder import check_run_folder, open_run_folder


def fly(
    map_spec: str = typer.Argument(..., metavar="MAP", help="Preset name or map file."),
    path: str = typer.Option(
        "astar",
        "--path",
        help=f"{', '.join(get_args(PlannerName))}, an eval.json (flies every successful seed), "
        f"or a navigator of `uavnav navigate` ({', '.join(REFERENCE_NAMES)}, or a run folder "
        "trained with a sensor): the path it takes through a map it has never seen, one episode "
        "per --seeds, its sensor set with --set sensor.KEY=V (a lidar by default).",
    ),
    out: Path = options.out_option("Run folder for flight.json, figures, exports."),
    config: Path | None = options.config_option("FlightConfig", "flight"),
    overrides: list[str] = options.set_option(
        "FlightConfig",
        "v_max=2 --set airframe=hummingbird",
        "; with a navigator --path also sensor.KEY=V, belief.KEY=V and mdp.KEY=V (the fields "
        "of `uavnav config navigate`)",
    ),
    seeds: int | None = options.seeds_option(1, "for a navigator --path: one episode each"),
    force: bool = options.force_option("the flight in --out (only a folder a flight wrote)"),
    trials: int = typer.Option(
        0,
        "--trials",
        min=0,
        help="Also fly N seeded draws of the disturbance (seeds disturbance.seed …) per path: "
        "DIR/monte_carlo.json and monte_carlo.png.",
    ),
) -> None:
    """Prune, smooth (minimum snap), check and fly a path; write DIR/flight.json, figures and
    exports."""
    from uavnav.config.convert import to_dict
    from uavnav.maps import load_map

    settings, navigating, navigated = _fly_settings(config, overrides, path, seeds)
    # Every refusal before the work, and the folder opened only after it: a flight refused on
    # the way (a clearance the map cannot give) leaves --out as it was, --force or not.
    check_run_folder(out, to_dict(settings), kind="flight", force=force, resumable=False)
    grid = load_map(map_spec)
    record, jobs = _flight_jobs(grid, path, navigated, navigating, seeds)
    flights, runs = _fly_jobs(grid, jobs, settings, trials)
    _write_flights(out, settings, force, grid, path, record, flights, runs)


def _fly_settings(
    config: Path | None, overrides: list[str], path: str, seeds: int | None
) -> tuple[Any, list[str], bool]:
    """The FlightConfig of --config and --set, the --set items meant for a navigator (sensor,
    belief, mdp), and whether --path is one; those items and --seeds are refused otherwise."""
    from uavnav.flight.mission import FlightConfig

    navigating = [item for item in overrides if item.strip().startswith(NAVIGATE_SECTIONS)]
    settings = load_config(FlightConfig, config, [o for o in overrides if o not in navigating])
    navigated = path in REFERENCE_NAMES or Path(path).is_dir()
    if (navigating or seeds is not None) and not navigated:
        given = "--seeds" if not navigating else f"--set {navigating[0]}"
        raise ConfigError(
            f"{given} applies to a path navigated through a sensor (--path "
            f"{' | '.join(REFERENCE_NAMES)} | RUN_FOLDER), not to --path {path}"
        )
    return settings, navigating, navigated


def _flight_jobs(
    grid: Any, path: str, navigated: bool, navigating: list[str], seeds: int | None
) -> tuple[NavigateFile | None, list[tuple[str, int | None, Any, Any]]]:
    """The paths --path names, as (label, seed, cells, the map they are checked in), and the
    navigate.json record when they were navigated through a sensor (else None)."""
    from uavnav.jobs.flight_folder import paths_from_eval

    if path in get_args(PlannerName):
        from uavnav.plan.anyangle import anyangle
        from uavnav.plan.astar import astar

        plan = (astar if path == "astar" else anyangle)(grid)
        return None, [(plan.planner, None, plan.cells, grid)]
    if path.endswith(".json"):
        return None, [(*job, grid) for job in paths_from_eval(grid, path)]
    if navigated:
        return _navigated_paths(grid, path, navigating, seeds)  # type: ignore[return-value]
    planners = ", ".join(get_args(PlannerName))
    raise ConfigError(
        f"--path must be {planners}, an eval.json file, a navigator "
        f"({', '.join(REFERENCE_NAMES)}) or a run folder, got {path!r}"
    )


def _fly_jobs(
    grid: Any, jobs: list[tuple[str, int | None, Any, Any]], settings: Any, trials: int
) -> tuple[list[Any], list[dict[str, Any]]]:
    """Fly every path (and its ``trials`` disturbance draws), printing a line for each."""
    from uavnav.flight.mission import fly as fly_one
    from uavnav.flight.mission import monte_carlo, safety_numbers

    flights, runs = [], []
    for label, seed, cells, seen in jobs:
        # a navigated path is smoothed and checked in the cells its drone flew through; the
        # true map judges it too (true_map), and draws it
        flight = fly_one(seen, cells, settings, label=label, seed=seed)
        if seen is not grid:
            true_map = safety_numbers(grid, flight.result, settings.clearance)
            flight = flight._replace(record=replace(flight.record, true_map=true_map))
        flights.append(flight)
        name = f"{label}{'' if seed is None else f' seed {seed}'}"
        _echo_flight(name, flight.record)
        if trials:
            mc = monte_carlo(seen, cells, settings, trials, label=label, seed=seed)
            runs.append(mc)
            _echo_trials(name, mc)
    return flights, runs


def _echo_flight(name: str, r: FlightRecord) -> None:
    """One flight's line: time, length, tracking error, clearance and the limit it met."""
    closest = "n/a" if r.min_clearance_m is None else f"{r.min_clearance_m:.3f} m"
    mark = " BELOW CLEARANCE" if r.below_clearance else ""
    mark = " COLLISION" if r.collision else mark
    typer.echo(
        f"{name}: {r.duration_s:.2f} s, "
        f"{r.flown_length_m:.2f} m flown, RMSE {100 * r.rmse_m:.3f} cm, "
        f"max {100 * r.max_error_m:.3f} cm, min clearance {closest} "
        f"(configured {r.clearance_m} m){mark}, active limit {r.active_limit}"
    )


def _echo_trials(name: str, mc: dict[str, Any]) -> None:
    """A path's disturbance trials in one line: rates and error percentiles."""
    typer.echo(
        f"{name}: {mc['trials']} trials, "
        f"collision rate {100 * mc['collision_rate']:.1f} %, "
        f"below clearance {100 * mc['below_clearance_rate']:.1f} %, RMSE p50/p95 "
        f"{100 * mc['rmse_m']['p50']:.2f}/{100 * mc['rmse_m']['p95']:.2f} cm, "
        f"max error p95 {100 * mc['max_error_m']['p95']:.2f} cm, min clearance "
        f"{_fmt_m(mc['min_clearance_m']['min'])}"
    )


def _write_flights(
    out: Path,
    settings: Any,
    force: bool,
    grid: Any,
    path: str,
    record: NavigateFile | None,
    flights: list[Any],
    runs: list[dict[str, Any]],
) -> None:
    """Open the run folder (only now, after every refusal) and write the flights into it, with
    navigate.json for navigated paths."""
    from uavnav.config.convert import to_dict
    from uavnav.jobs.flight_folder import write_flight_folder

    open_run_folder(
        out,
        to_dict(settings),
        kind="flight",
        force=force,
        extra={
            "map": grid.describe(),
            "path": path,
            **({"navigate": record.navigate} if record is not None else {}),
        },
        grid=grid,
        resumable=False,
    )
    if record is not None:
        write_navigate(out / "navigate.json", record)
    written = write_flight_folder(grid, flights, out, settings, runs)
    extra = ", monte_carlo.json and .png" if runs else ""
    typer.echo(f"wrote {written} ({len(flights)} flight(s)), figures{extra} and exports/")


#: The ``--set`` sections of the navigate settings, for a navigated ``--path``.
NAVIGATE_SECTIONS = ("sensor.", "belief.", "mdp.")


def _navigated_paths(
    grid: Any, policy: str, overrides: list[str], seeds: int | None
) -> tuple[NavigateFile, list[tuple[str, int, list[list[int]], Any]]]:
    """navigate.json's record of one episode per seed of ``policy`` through the sensor, and the
    (label, seed, true cells, :func:`~uavnav.jobs.navigate.flown_corridor`) of those that reached
    the goal (the others are reported here)."""
    from uavnav.cli.navigate import policy_navigator, policy_settings
    from uavnav.config.convert import to_dict
    from uavnav.jobs.navigate import episode_summary, flown_corridor, run_episodes

    saved, cfg = policy_settings(policy, None, overrides, seeds)
    navigator = policy_navigator(policy, saved, cfg, grid)
    ran = run_episodes(grid, navigator, cfg)
    episodes = [e.record() for e in ran]
    jobs: list[tuple[str, int, list[list[int]], Any]] = []
    for e in ran:
        if e.success:
            jobs.append((navigator.name, e.seed, e.path, flown_corridor(grid, e.path)))
        else:
            typer.echo(
                f"{navigator.name} seed {e.seed}: {e.outcome} after {e.steps} steps, not flown"
            )
    record = NavigateFile(
        map=grid.describe(),
        policy=navigator.name,
        navigate=to_dict(cfg),
        summary=episode_summary([e.to_json() for e in episodes]),
        episodes=tuple(episodes),
    )
    if not jobs:
        outcomes = ", ".join(e.outcome for e in episodes)
        raise ConfigError(
            f"--path {policy}: no episode reached the goal ({outcomes}), so there is no path to fly"
        )
    return record, jobs


def _fmt_m(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3f} m"
