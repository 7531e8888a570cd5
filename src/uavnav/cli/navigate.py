"""``uavnav navigate``: fly a navigator through a map it has never seen, from a range sensor."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from uavnav.cli import options
from uavnav.plan.navigators import REFERENCE_NAMES
from uavnav.records.navigate_file import NavigateFile


def navigate(
    map_spec: str = typer.Argument(..., metavar="MAP", help="Preset name or map file."),
    policy: str = typer.Option(
        "dstar-lite",
        "--policy",
        "-p",
        help=f"{', '.join(REFERENCE_NAMES)} (the navigators that do not learn; the oracle is A* "
        "on the true map), or a `train` / `train-generalist` run folder (one trained without a "
        "sensor needs --set sensor.kind=none: the known map).",
    ),
    out: Path = options.out_option(
        "Run folder for navigate.json, belief_seed{K}.npz, viewer.html (the belief step by "
        "step), scans/ and (--fly) flight_seed{K}.json."
    ),
    seeds: int | None = options.seeds_option(1, "one episode each, its own sensor noise"),
    scans: bool = typer.Option(
        False, "--scans", help="Also write every scan as scans/seed{K}/{step:05d}.pcd."
    ),
    fly: bool = typer.Option(
        False,
        "--fly",
        help="Also fly every episode as its map is discovered (a minimum-snap segment "
        "re-solved from the vehicle's reference state at each new plan): flight_seed{K}.json; "
        "--set flight.KEY=V (uavnav fly's settings, e.g. flight.disturbance.wind=3) and "
        "horizon.KEY=V.",
    ),
    trials: int = typer.Option(
        0,
        "--trials",
        min=0,
        help="With --fly: also fly each episode's reference under N draws of the disturbance "
        "(seeds flight.disturbance.seed …): monte_carlo_seed{K}.json.",
    ),
    config: Path | None = options.config_option("NavigateConfig", "navigate"),
    overrides: list[str] = options.set_option(
        "NavigateConfig", "sensor.range_noise=0.02 --set sensor.dropout=0.05"
    ),
    force: bool = options.force_option("the navigate run in --out (only a folder one wrote)"),
) -> None:
    """Episodes of a navigator in an unknown map: it sees only its belief, built from noisy
    scans at a drifting pose estimate; collisions are judged on the true map."""
    from uavnav.config.convert import to_dict
    from uavnav.errors import ConfigError
    from uavnav.jobs.navigate import check_flight_settings
    from uavnav.jobs.navigate import navigate as run_navigate
    from uavnav.maps import load_map
    from uavnav.run_folder import open_run_folder

    saved, settings = policy_settings(policy, config, overrides, seeds)
    check_flight_settings(settings, fly, overrides)
    if trials and not fly:
        raise ConfigError("--trials flies each episode N times: add --fly")
    grid = load_map(map_spec)
    navigator = policy_navigator(policy, saved, settings, grid)
    open_run_folder(
        out,
        to_dict(settings),
        kind="navigate",
        force=force,
        extra={"map": grid.describe(), "policy": policy},
        grid=grid,
        resumable=False,
    )
    data = run_navigate(
        grid,
        navigator,
        settings,
        Path(out),
        scans=scans,
        progress=_echo_episode,
        fly=fly,
        trials=trials,
    )
    _echo_summary(data, f"{navigator.name} on {grid.name}", Path(out) / "navigate.json", fly)


def _echo_episode(e: Any) -> None:
    """One episode's line (a :class:`~uavnav.jobs.navigate.Episode`), printed as it ends."""
    ms = e.decision_ms
    mean = sum(ms) / len(ms) if ms else float("nan")
    typer.echo(
        f"seed {e.seed}: {e.outcome}, {e.steps} steps (oracle {e.oracle_steps}), "
        f"{e.collisions} collisions, {e.replans} replans, decision {mean:.2f} ms mean"
    )


def _echo_summary(data: NavigateFile, what: str, written: Path, fly: bool) -> None:
    """The run's summary lines: the episodes, and with ``fly`` the flights and their trials."""
    s = data.summary
    ratio = "–" if s["steps_over_oracle"] is None else f"{s['steps_over_oracle']:.3f}"
    typer.echo(
        f"{what}: success {100 * s['success_rate']:.0f} % of "
        f"{s['episodes']}, steps / oracle {ratio}, {s['collisions']} collisions; wrote "
        f"{written}"
    )
    if not fly:
        return
    assert data.flight is not None  # flown: navigate.json records the flights
    f = data.flight["summary"]
    clearance = "–" if f["min_clearance_m"] is None else f"{f['min_clearance_m']:.3f} m"
    typer.echo(
        f"flown: {f['flights']} flight(s), {f['reached_goal']} at the goal, "
        f"{f['flights_with_collision']} with a collision on the true map, min clearance "
        f"{clearance}, {f['replans_mean']} replans mean ({f['replans_refused']} refused)"
    )
    if "trials" in f:
        mc = f["trials"]
        typer.echo(
            f"Monte Carlo: {mc['flights']} flights, collision rate "
            f"{100 * mc['collision_rate']:.1f} %, min clearance "
            f"{mc['min_clearance_m']['min']:.3f} m (p5 {mc['min_clearance_m']['p5']:.3f})"
        )


def policy_settings(
    policy: str, config: Path | None, overrides: list[str], seeds: int | None
) -> tuple[Any, Any]:
    """The TrainConfig of a run folder ``policy`` (None for a reference navigator) and the
    NavigateConfig it navigates with: its own sensor and belief model under what is given
    (``--config``, ``--set``, ``--seeds``); a run trained without a sensor is refused where the
    sensor is on."""
    from uavnav.config import load_config
    from uavnav.config.convert import to_dict
    from uavnav.jobs.navigate import NavigateConfig

    saved = None if policy in REFERENCE_NAMES else _trained_config(policy)
    base: dict[str, object] = {}
    if saved is not None and saved.sensor.kind != "none":
        base = {"sensor": to_dict(saved.sensor), "belief": to_dict(saved.belief)}
    given = options.given_run_size(seeds, None)
    settings = load_config(NavigateConfig, config, overrides, given, base=base)
    if saved is not None:
        _require_its_world(policy, saved, settings)
    return saved, settings


def policy_navigator(policy: str, saved: Any, settings: Any, grid: Any) -> Any:
    """The navigator of ``policy`` on ``grid``, after the checks that need the map (a goal
    reachable on the true map, a belief and scan that fit in memory)."""
    from uavnav.jobs.navigate import check_fits
    from uavnav.plan.navigators import reference_navigator

    grid.require_reachable()
    check_fits(grid, settings)
    if saved is None:
        return reference_navigator(policy, grid)
    return _learned_navigator(_trained_policy(policy), grid, policy)


def _trained_config(policy: str) -> Any:
    """The TrainConfig of a ``train`` or ``train-generalist`` run folder, or a clear refusal."""
    from uavnav.errors import ConfigError
    from uavnav.learn.config import TrainConfig
    from uavnav.learn.generalist import GeneralistConfig
    from uavnav.learn.policy import read_run_config
    from uavnav.run_folder import read_manifest

    folder = Path(policy)
    if not folder.is_dir():
        raise ConfigError(
            f"--policy {policy!r} is neither a navigator ({', '.join(REFERENCE_NAMES)}) nor a "
            "run folder"
        )
    kind = read_manifest(folder).get("kind")
    if kind not in ("train", "generalist"):
        raise ConfigError(
            f"--policy {policy}: that folder holds a {kind!r} run, not a trained learner (a "
            "`uavnav train` or `train-generalist` run folder)"
        )
    if kind == "train":
        return read_run_config(folder / "config.yaml", TrainConfig)
    return read_run_config(folder / "config.yaml", GeneralistConfig).train


def _require_its_world(policy: str, saved: Any, settings: Any) -> None:
    """Refuse a run trained without a sensor in a world with one: its network reads the map,
    which only the known-map world (sensor.kind none) hands it."""
    from uavnav.errors import ConfigError

    if saved.sensor.kind == "none" and settings.sensor.kind != "none":
        raise ConfigError(
            f"--policy {policy}: that run was trained without a sensor (sensor.kind none), on "
            f"the whole map; it cannot navigate a map it has not seen through the "
            f"{settings.sensor.kind} (use --set sensor.kind=none to hand it the true map, or "
            "train with --set sensor.kind=lidar --set observation.kind=belief_patch)"
        )


def _trained_policy(policy: str) -> Any:
    """The networks of a finished run folder (refused when unfinished or damaged)."""
    from uavnav.learn.policy import load_policy

    return load_policy(Path(policy))


def _learned_navigator(trained: Any, grid: Any, policy: str) -> Any:
    """The first seed's network of a run, refused on a map whose observation it cannot read
    (one-hot or belief_grid on another shape): on the belief when it trained with a sensor, on
    the true map when it trained without one."""
    import jax

    from uavnav.errors import ConfigError
    from uavnav.learn.known_map import KnownMapNavigator
    from uavnav.learn.memory import network_input_size
    from uavnav.learn.sensing import LearnedNavigator

    config = trained.config
    label = f"{config.variant} (seed {config.seeds[0]})"
    first = jax.tree.map(lambda x: x[0], trained.params)
    if config.learner.network == "mlp":
        want = network_input_size(config, grid.shape)
        got = int(trained.params[0].w.shape[1])
        if got != want:
            raise ConfigError(
                f"--policy {policy}: its network reads {got} numbers, but observation.kind "
                f"{config.observation.kind!r} on a {grid.shape} map gives {want}; it was "
                f"trained on a {trained.train_shape} map"
            )
    if config.sensor.kind == "none":
        return KnownMapNavigator(first, config, label)
    return LearnedNavigator(first, config, label)
