"""``uavnav fly``: fly a planned or learned path on the quadrotor model and write a run folder."""

from __future__ import annotations

from pathlib import Path
from typing import Any, get_args

import typer

from uavnav.cli import options
from uavnav.config import load_config
from uavnav.errors import ConfigError
from uavnav.plan.config import PlannerName
from uavnav.plan.navigators import REFERENCE_NAMES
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
    from uavnav.flight.mission import FlightConfig, monte_carlo, safety_numbers
    from uavnav.flight.mission import fly as fly_one
    from uavnav.jobs.flight_folder import paths_from_eval, write_flight_folder
    from uavnav.maps import load_map

    navigating = [item for item in overrides if item.strip().startswith(NAVIGATE_SECTIONS)]
    settings = load_config(FlightConfig, config, [o for o in overrides if o not in navigating])
    navigated = path in REFERENCE_NAMES or Path(path).is_dir()
    if (navigating or seeds is not None) and not navigated:
        given = "--seeds" if not navigating else f"--set {navigating[0]}"
        raise ConfigError(
            f"{given} applies to a path navigated through a sensor (--path "
            f"{' | '.join(REFERENCE_NAMES)} | RUN_FOLDER), not to --path {path}"
        )
    # Every refusal before the work, and the folder opened only after it: a flight refused on
    # the way (a clearance the map cannot give) leaves --out as it was, --force or not.
    check_run_folder(out, to_dict(settings), kind="flight", force=force, resumable=False)
    grid = load_map(map_spec)
    if path in get_args(PlannerName):
        from uavnav.plan.anyangle import anyangle
        from uavnav.plan.astar import astar

        plan = (astar if path == "astar" else anyangle)(grid)
        jobs = [(plan.planner, None, plan.cells, grid)]
    elif path.endswith(".json"):
        jobs = [(*job, grid) for job in paths_from_eval(grid, path)]
    elif navigated:
        record, jobs = _navigated_paths(grid, path, navigating, seeds)
    else:
        planners = ", ".join(get_args(PlannerName))
        raise ConfigError(
            f"--path must be {planners}, an eval.json file, a navigator "
            f"({', '.join(REFERENCE_NAMES)}) or a run folder, got {path!r}"
        )
    flights, runs = [], []
    for label, seed, cells, seen in jobs:
        # a navigated path is smoothed and checked in the cells its drone flew through; the
        # true map judges it too (true_map), and draws it
        flight = fly_one(seen, cells, settings, label=label, seed=seed)
        if seen is not grid:
            flight.record["true_map"] = safety_numbers(grid, flight.result, settings.clearance)
        flights.append(flight)
        r = flight.record
        name = f"{label}{'' if seed is None else f' seed {seed}'}"
        closest = "n/a" if r["min_clearance_m"] is None else f"{r['min_clearance_m']:.3f} m"
        mark = " BELOW CLEARANCE" if r["below_clearance"] else ""
        mark = " COLLISION" if r["collision"] else mark
        typer.echo(
            f"{name}: {r['duration_s']:.2f} s, "
            f"{r['flown_length_m']:.2f} m flown, RMSE {100 * r['rmse_m']:.3f} cm, "
            f"max {100 * r['max_error_m']:.3f} cm, min clearance {closest} "
            f"(configured {r['clearance_m']} m){mark}, active limit {r['active_limit']}"
        )
        if trials:
            mc = monte_carlo(seen, cells, settings, trials, label=label, seed=seed)
            runs.append(mc)
            typer.echo(
                f"{name}: {mc['trials']} trials, "
                f"collision rate {100 * mc['collision_rate']:.1f} %, "
                f"below clearance {100 * mc['below_clearance_rate']:.1f} %, RMSE p50/p95 "
                f"{100 * mc['rmse_m']['p50']:.2f}/{100 * mc['rmse_m']['p95']:.2f} cm, "
                f"max error p95 {100 * mc['max_error_m']['p95']:.2f} cm, min clearance "
                f"{_fmt_m(mc['min_clearance_m']['min'])}"
            )
    open_run_folder(
        out,
        to_dict(settings),
        kind="flight",
        force=force,
        extra={
            "map": grid.describe(),
            "path": path,
            **({"navigate": record.navigate} if navigated else {}),
        },
        grid=grid,
        resumable=False,
    )
    if navigated:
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
