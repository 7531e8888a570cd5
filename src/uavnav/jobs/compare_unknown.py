"""The comparison on a map the drone has never seen: every learner and every navigator that does
not learn, flown through the same sensor.

With ``sensor.kind`` other than none, ``uavnav compare`` trains its learners on the belief
(:mod:`uavnav.learn.sensing`); this module then flies each seed's network and each reference
navigator of :mod:`uavnav.plan.navigators` (D* Lite, replanned A*, mdp-planning, the rule, the
oracle) once per seed through the run's sensor, the seed drawing the noise, so that every row
meets the same noise on the same seed. Each row is written as ``navigate/NAME.json`` in
``navigate.json``'s format (:mod:`uavnav.jobs.navigate`), which the report reads (success, steps
over the oracle's, collisions with the TRUE map, replans, decision time), and the first seed's
belief with its growth as ``navigate/NAME_belief_seed{K}.npz``, which the report's belief viewer
plays (``viewer_unknown.html``).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from uavnav.jobs.navigate import NavigateConfig, World, episode_summary, sensor_record
from uavnav.maps.grid import GridMap
from uavnav.mdp.belief_growth import belief_file, write_belief
from uavnav.plan.astar import astar
from uavnav.plan.navigators import REFERENCE_NAMES, Navigator, reference_navigator
from uavnav.records.navigate_file import NavigateFile, write_navigate

if TYPE_CHECKING:
    from uavnav.jobs.compare import CompareConfig

#: The folder of a compare run that holds the rows flown through the sensor.
FOLDER = "navigate"


def navigate_config(config: CompareConfig) -> NavigateConfig:
    """The navigate settings of a comparison: its sensor, belief model, rules and seeds."""
    return NavigateConfig(
        sensor=config.sensor, belief=config.belief, mdp=config.mdp, seeds=config.seeds
    )


def row(
    world: World,
    name: str,
    navigators: list[tuple[int, Navigator]],
    learned: bool,
    oracle_steps: int,
    beliefs: Path | None = None,
) -> NavigateFile:
    """``navigate.json``'s record of one row: each (seed, navigator) flown once, with that seed's
    noise (a learner has one network per seed; a reference the same navigator for every seed);
    ``oracle_steps``: A*'s on the true map. With ``beliefs`` (a folder), the first seed's
    belief and its growth go to ``beliefs/{name}_belief_seed{K}.npz`` (the belief viewer's)."""
    runs = [world.run(nav, seed, oracle_steps, None) for seed, nav in navigators]
    if beliefs is not None and runs and runs[0][1] is not None:
        (episode, belief), seed = runs[0], navigators[0][0]
        write_belief(
            belief_file(beliefs, seed, name), belief.log_odds, belief.known, episode.growth
        )
    episodes = [episode.record() for episode, _ in runs]
    return NavigateFile(
        map=world.grid.describe(),
        policy=name,
        learned=learned,
        sensor=sensor_record(world.cfg, world.grid),
        belief=world.cfg.belief.to_json(),
        max_steps=world.cfg.mdp.max_steps,
        summary=episode_summary([e.to_json() for e in episodes]),
        episodes=tuple(episodes),
    )


def learner_navigators(folder: Path, label: str) -> list[tuple[int, Navigator]]:
    """Each seed's network of a trained run folder, as a navigator."""
    import jax

    from uavnav.learn.policy import load_policy
    from uavnav.learn.sensing import LearnedNavigator

    trained = load_policy(folder)
    cfg = trained.config
    return [
        (
            seed,
            LearnedNavigator(
                jax.tree.map(lambda x, i=i: x[i], trained.params), cfg, f"{label} (seed {seed})"
            ),
        )
        for i, seed in enumerate(cfg.seeds)
    ]


def navigate_rows(grid: GridMap, config: CompareConfig, out: Path) -> list[str]:
    """Fly every learner of ``out/train`` and every reference through the sensor; write
    ``out/navigate/NAME.json`` (a row already written is kept: the run resumes). Returns the
    row names, learners first."""
    world = World(grid, navigate_config(config))
    oracle_steps = astar(grid).steps
    names = []
    for variant in config.learners():
        names.append(variant)
        target = out / FOLDER / f"{variant}.json"
        if not target.is_file():
            navigators = learner_navigators(out / "train" / variant, variant)
            data = row(world, variant, navigators, True, oracle_steps, out / FOLDER)
            write_navigate(target, data)
    for name in REFERENCE_NAMES:
        names.append(name)
        target = out / FOLDER / f"{name}.json"
        if not target.is_file():
            navigator = reference_navigator(name, grid)
            shared = [(seed, navigator) for seed in config.seeds]
            write_navigate(target, row(world, name, shared, False, oracle_steps, out / FOLDER))
    return names
