"""The main job: every learner on one map over the same seeds, flown and reported.

``compare`` trains each learner (same map, network, initialisation, ε schedule and seeds),
evaluates every seed's greedy policy, prunes, smooths and flies each successful path, computes
the references (A*, any-angle, the learning-free rule, and value iteration on the MDP's own
rewards), and builds the figures and report (``uavnav.report``). Its ``config.yaml`` records
every learner's effective learner block, so ``--config`` of it repeats the run. It
resumes: a learner whose ``eval.json`` exists is kept, a half-trained one continues from its
checkpoint. With ``workers`` > 1 the learners train in that many worker processes at once
(:mod:`uavnav.workers`), the costliest first; the files are the same bits as with one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from uavnav.config.convert import coerce_fields, from_dict, to_dict
from uavnav.config.describe import field_default
from uavnav.errors import ConfigError
from uavnav.flight.mission import FlightConfig
from uavnav.learn.config import (
    ABLATIONS,
    COMPARED_VARIANTS,
    VARIANTS,
    LearnerConfig,
    TrainConfig,
)
from uavnav.maps.grid import GridMap
from uavnav.mdp.belief import BeliefConfig
from uavnav.mdp.core import MDPConfig
from uavnav.mdp.observations import ObservationConfig
from uavnav.mdp.sensor import SensorConfig
from uavnav.records.eval_file import EvalFile, read_eval
from uavnav.records.flight_file import FlightRecord, write_compare_flights
from uavnav.records.progress_file import read_episodes_done
from uavnav.records.references_file import (
    MdpPlanningReference,
    PlannerReference,
    ReferencesFile,
    RolloutReference,
    write_references,
)
from uavnav.run_folder import open_run_folder
from uavnav.workers import Job, check_workers, run_jobs

if TYPE_CHECKING:
    from uavnav.learn.rollout import RolloutBatch

#: Fewest episodes a comparison accepts: the rolling success rate needs a window to mean much.
MIN_EPISODES = 10


@dataclass(frozen=True)
class CompareConfig:
    """What ``uavnav compare`` runs. Defaults are sized so the README demo takes minutes."""

    variants: tuple[str, ...] = COMPARED_VARIANTS
    """Learners to compare: the paper's four and proposed-plus (the four alone:
    --variants dqn,dqn-er,dqn-rs,proposed)."""
    ablations: bool = False
    """Also run the ablations (config.ABLATIONS): proposed without PER, L2 or the tie-break, and
    proposed-plus without each of the switches it adds."""
    episodes: int = field_default(TrainConfig, "episodes")
    """Training episodes per seed (the paper's proposed learner is judged at 1500)."""
    seeds: tuple[int, ...] = (0, 1, 2)
    """Seeds shared by every learner."""
    checkpoint_every: int = field_default(TrainConfig, "checkpoint_every")
    """Episodes between training checkpoints."""
    mdp: MDPConfig = field(default_factory=MDPConfig)
    """Rewards and rules of the grid world."""
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    """State encoding seen by the network (belief_patch or belief_grid with a sensor)."""
    sensor: SensorConfig = field(default_factory=SensorConfig)
    """The range sensor of every learner: "none" (default) gives them the whole map; "lidar" or
    "depth" makes the map unknown, and the report adds every learner and the navigators that do
    not learn flown through it (navigate/NAME.json, :mod:`uavnav.jobs.compare_unknown`)."""
    belief: BeliefConfig = field(default_factory=BeliefConfig)
    """OctoMap's sensor model of the belief map (with a sensor only)."""
    learner: dict[str, Any] = field(default_factory=dict)
    """LearnerConfig fields (see `uavnav config train`) given to every learner, over its
    variant's switches: --set learner.l2=0.5 trains every learner with λ = 0.5."""
    per_learner: dict[str, dict[str, Any]] = field(default_factory=dict)
    """LearnerConfig fields of single learners, over `learner`: --set proposed.learner.l2=0
    (or a `proposed: {learner: {l2: 0}}` section) is recorded here as {proposed: {l2: 0}}. A
    run's config.yaml holds every learner's effective block here (and `learner` empty)."""
    flight: FlightConfig = field(default_factory=FlightConfig)
    """Trajectory generation and simulated flight of the greedy paths."""
    generalist_maps: int = 100
    """Held-out maps a generalist checkpoint (--generalist) is evaluated on."""

    @classmethod
    def resolve_config(cls, data: dict[str, Any]) -> dict[str, Any]:
        """``data`` with each ``<variant>: {learner: …}`` section moved into ``per_learner``."""
        sections = {k: v for k, v in data.items() if k in VARIANTS}
        if not sections:
            return data
        per_learner = dict(data.get("per_learner") or {})
        for variant, section in sections.items():
            if not isinstance(section, dict) or set(section) - {"learner"}:
                keys = sorted(section) if isinstance(section, dict) else section
                raise ConfigError(
                    f"{variant}: only {variant}.learner.KEY can be set for one learner, got "
                    f"{keys!r}"
                )
            own = section.get("learner") or {}
            if not isinstance(own, dict):
                raise ConfigError(f"{variant}.learner must be a mapping, got {own!r}")
            per_learner[variant] = {**(per_learner.get(variant) or {}), **own}
        rest = {k: v for k, v in data.items() if k not in sections}
        return {**rest, "per_learner": per_learner}

    def __post_init__(self) -> None:
        unknown = [v for v in self.variants if v not in VARIANTS]
        if unknown:
            raise ConfigError(f"unknown variant(s) {unknown}; available: {sorted(VARIANTS)}")
        if not self.variants:
            raise ConfigError("variants must name at least one learner")
        if not self.seeds:
            raise ConfigError("seeds must list at least one seed (--seeds K with K ≥ 1)")
        if self.generalist_maps < 1:
            raise ConfigError(f"generalist_maps must be ≥ 1, got {self.generalist_maps}")
        if self.episodes < MIN_EPISODES:
            raise ConfigError(
                f"episodes must be ≥ {MIN_EPISODES} to evaluate a learner, got {self.episodes}"
            )
        # Values as their fields' types, so config.yaml records 0.001 for --set learner.l2=1e-3.
        object.__setattr__(self, "learner", coerce_fields(LearnerConfig, self.learner, "learner"))
        stray = sorted(set(self.per_learner) - set(self.learners()))
        if stray:
            raise ConfigError(
                f"per-learner settings for {stray}, which this comparison does not train; "
                f"it trains {list(self.learners())}"
            )
        own = {
            v: coerce_fields(LearnerConfig, values, f"{v}.learner")
            for v, values in self.per_learner.items()
        }
        object.__setattr__(self, "per_learner", own)
        self._refuse_shadowed()
        for variant in self.learners():  # every learner's values must hold together
            try:
                self.train_config(variant)
            except ConfigError as exc:
                raise ConfigError(f"{variant}: {exc}") from None

    def _refuse_shadowed(self) -> None:
        """A per-learner block that gives every field (as a run's config.yaml records it) lies
        over ``learner``: refuse a ``learner`` value it would silently undo."""
        every = {f.name for f in fields(LearnerConfig)}
        for variant, block in self.per_learner.items():
            if not every <= set(block):
                continue
            for key, value in self.learner.items():
                if block[key] != value:
                    raise ConfigError(
                        f"learner.{key} = {value!r} would not reach {variant}: its "
                        f"{variant}.learner block gives every field (as a run's config.yaml "
                        f"records it), {key} = {block[key]!r}; set {variant}.learner.{key} "
                        "instead"
                    )

    def recorded(self) -> CompareConfig:
        """This comparison as its ``config.yaml`` records it: ``learner`` empty and each
        learner's effective learner block (its preset's switches and every value laid over them)
        in ``per_learner``, so ``--config`` of the file trains the same learners whatever the
        presets and defaults of the version reading it."""
        blocks = {v: to_dict(self.train_config(v).learner) for v in self.learners()}
        return replace(self, learner={}, per_learner=blocks)

    def learners(self) -> tuple[str, ...]:
        """Variants in run order, ablations appended when asked for."""
        extra = tuple(a for a in ABLATIONS if a not in self.variants) if self.ablations else ()
        return (*self.variants, *extra)

    def train_config(self, variant: str) -> TrainConfig:
        """The training config of one learner of this comparison: LearnerConfig's defaults ←
        the variant's switches ← ``learner`` ← ``per_learner[variant]``."""
        own = self.per_learner.get(variant, {})
        return from_dict(
            TrainConfig,
            {
                "variant": variant,
                "episodes": self.episodes,
                "seeds": self.seeds,
                "checkpoint_every": self.checkpoint_every,
                "mdp": self.mdp,
                "observation": self.observation,
                "sensor": self.sensor,
                "belief": self.belief,
                "learner": {**self.learner, **own},
            },
        )


def references(
    grid: GridMap, mdp: MDPConfig | None = None, gamma: float | None = None
) -> ReferencesFile:
    """A* (optimal steps) and any-angle (shortest length) references, lengths after pruning,
    the learning-free rule's own greedy roll-out without (``rule``) and with (``rule_memory``)
    the per-episode visit memory, and value iteration on the MDP's own rewards with discount
    ``gamma`` (``mdp_planning``, default: LearnerConfig's γ): what a learner achieves beyond
    these is learned."""
    from uavnav.plan.anyangle import anyangle
    from uavnav.plan.astar import astar

    mdp = mdp or MDPConfig()
    planners = {
        name: PlannerReference(
            steps=result.steps,
            length=round(result.pruned_length, 6),
            waypoints=result.waypoints,
            grid_length=round(result.length, 6),
        )
        for name, result in (("astar", astar(grid)), ("anyangle", anyangle(grid)))
    }
    gamma = field_default(LearnerConfig, "gamma") if gamma is None else gamma
    return ReferencesFile(
        **planners,
        rule=rule_reference(grid, mdp, visit_memory=False),
        rule_memory=rule_reference(grid, mdp, visit_memory=True),
        mdp_planning=mdp_planning_reference(grid, mdp, gamma),
    )


def _rollout_record(grid: GridMap, batch: RolloutBatch) -> RolloutReference:
    """A one-episode roll-out's success, steps and outcome; the path and its lengths only when
    it arrives (``length`` after waypoint pruning, as for the planners)."""
    from uavnav.mdp.core import OUTCOME_NAMES
    from uavnav.plan.waypoints import path_length, prune_waypoints

    steps = int(batch.steps[0, 0])
    outcome = OUTCOME_NAMES[int(batch.outcome[0, 0])]
    if outcome != "goal":
        return RolloutReference(success=False, steps=steps, outcome=outcome)
    cells = np.asarray(batch.paths[0, 0, : steps + 1])
    waypoints = prune_waypoints(grid.occupancy, cells)
    return RolloutReference(
        success=True,
        steps=steps,
        outcome=outcome,
        cells=cells,
        grid_length=round(path_length(cells), 6),
        length=round(path_length(waypoints), 6),
        waypoints=np.asarray(waypoints),
    )


def rule_reference(grid: GridMap, mdp: MDPConfig, *, visit_memory: bool) -> RolloutReference:
    """The rule alone (step to the valid neighbour nearest the goal) from the start, as
    :func:`_rollout_record`."""
    from uavnav.learn.bank import map_bank
    from uavnav.learn.rollout import rule_rollouts

    return _rollout_record(grid, rule_rollouts(map_bank(grid), mdp, visit_memory=visit_memory))


def mdp_planning_reference(grid: GridMap, mdp: MDPConfig, gamma: float) -> MdpPlanningReference:
    """Value iteration on the MDP's own rewards (nothing learned), rolled out greedily from the
    start (:mod:`uavnav.learn.mdp_planning`): :func:`_rollout_record` plus ``gamma``, the
    ``sweeps`` made and whether they ``converged``."""
    from uavnav.learn.mdp_planning import mdp_planning_rollout

    batch, plan = mdp_planning_rollout(grid, mdp, gamma)
    return MdpPlanningReference(
        **vars(_rollout_record(grid, batch)),
        gamma=gamma,
        sweeps=plan.sweeps,
        converged=plan.converged,
    )


def references_gamma(config: CompareConfig) -> float:
    """The discount the learners of ``config`` plan with: proposed-plus's when it is compared
    (the reference is set against it), else the first learner's."""
    names = config.learners()
    name = "proposed-plus" if "proposed-plus" in names else names[0]
    return config.train_config(name).learner.gamma


def fly_learner(grid: GridMap, evaluation: EvalFile, flight: FlightConfig) -> list[FlightRecord]:
    """flight.json records of every seed whose greedy rollout reached the goal."""
    from uavnav.flight.mission import fly_path

    records = []
    for entry in evaluation.seeds:
        if entry.success:
            records.append(
                fly_path(
                    grid, entry.path.tolist(), flight, label=evaluation.variant, seed=entry.seed
                )
            )
    return records


def train_learner(
    grid: GridMap,
    config: TrainConfig,
    folder: Path,
    *,
    progress: bool = False,
    report: Callable[[int], object] | None = None,
) -> EvalFile:
    """Train one learner of a comparison into ``folder`` (continuing a started one); its
    eval.json record. ``report``: called with the episodes done after every chunk."""
    from uavnav.jobs.train_run import train_run

    again = (folder / "manifest.json").is_file()
    return train_run(
        grid, config, folder, resume=again, progress=progress, on_chunk=report
    ).evaluation


#: Relative cost of one training step by experience source, and factors of the switches that
#: add work per update: what orders the learners for the workers, costliest first. From one
#: `compare paper --seeds 5 --episodes 2000 --workers 1` on the 2-core machine (dqn 18 s, dqn-er
#: 67 s, dqn-rs 66 s, proposed 99 s, proposed-plus 145 s; docs/parallel.md).
STEP_COST = {"none": 0.3, "uniform": 1.0, "prioritized": 1.5}
SWITCH_COST = {"double_q": 1.25, "fourier_features": 1.15}


def training_cost(config: TrainConfig) -> float:
    """Expected run time of ``config``, relative: episodes × seeds × step cost."""
    learner = config.learner
    # an update every n-th step: acting still costs every step (the square root is assumed)
    step = STEP_COST[learner.replay] / max(learner.train_every, 1) ** 0.5
    for switch, factor in SWITCH_COST.items():
        if getattr(learner, switch):
            step *= factor
    return config.episodes * len(config.seeds) * step


def train_in_workers(
    grid: GridMap, config: CompareConfig, out: Path, workers: int, *, progress: bool
) -> None:
    """Train every learner without an eval.json in ``workers`` processes, the costliest first."""
    jobs = []
    for variant in config.learners():
        folder = out / "train" / variant
        if (folder / "eval.json").is_file():
            continue
        cfg = config.train_config(variant)
        jobs.append(
            Job(
                key=variant,
                run=train_learner,
                args=(grid, cfg, folder),
                cost=training_cost(cfg),
                total=cfg.episodes,
                done=read_episodes_done(folder) or 0,
            )
        )
    if len(jobs) > 1:
        run_jobs(jobs, workers, progress=progress, desc="learners")


def compare(
    grid: GridMap,
    config: CompareConfig,
    out: str | Path,
    *,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    report: bool = True,
    generalist: str | Path | None = None,
    workers: int = 1,
) -> Path:
    """Run the whole comparison into ``out``; returns the run folder.

    ``workers`` > 1 trains the learners in that many processes at once; 1 trains them one
    after another in this process.

    With ``generalist`` (a ``uavnav train-generalist`` folder), its policy is also evaluated on
    held-out random maps beside this run's one-map ``proposed`` policy (the paper's coordinate
    encoding) and A*, into ``generalist.json`` / ``generalist.png``, which the report shows.
    """
    _refuse_before_opening(grid, config, generalist, workers)
    out = Path(out)
    resumed = open_run_folder(
        out,
        to_dict(config.recorded()),
        kind="compare",
        force=force,
        resume=resume,
        extra={
            "map": grid.describe(),
            "seeds": list(config.seeds),
            "variants": list(config.learners()),
        },
        grid=grid,
    )
    if not resumed:
        grid.save(out / "map.npz")
    write_references(
        out / "references.json", references(grid, config.mdp, references_gamma(config))
    )
    _train_and_fly(grid, config, out, workers, progress)
    if config.sensor.kind != "none":
        from uavnav.jobs.compare_unknown import navigate_rows

        navigate_rows(grid, config, out)
    if generalist is not None:
        _evaluate_generalist(generalist, config, out)
    if report:
        from uavnav.report.report import build_report

        build_report(out)
    return out


def _refuse_before_opening(
    grid: GridMap, config: CompareConfig, generalist: str | Path | None, workers: int
) -> None:
    """Every refusal that needs no run folder, before one opens: the workers, an unreachable
    goal, a learner too big for memory, a sensor's belief that does not fit, a bad generalist
    checkpoint."""
    check_workers(workers)
    grid.require_reachable()
    from uavnav.learn.memory import check_training_memory, network_input_size

    for variant in config.learners():  # refuse an oversized learner before the folder opens
        cfg = config.train_config(variant)
        check_training_memory(cfg, network_input_size(cfg, grid.shape), grid_shape=grid.shape)
    if config.sensor.kind != "none":
        from uavnav.jobs.compare_unknown import navigate_config
        from uavnav.jobs.navigate import check_fits

        check_fits(grid, navigate_config(config))
    if generalist is not None:
        from uavnav.learn.policy import load_policy

        load_policy(generalist)  # refuse a bad checkpoint before any training


def _train_and_fly(
    grid: GridMap, config: CompareConfig, out: Path, workers: int, progress: bool
) -> None:
    """Train every learner not yet evaluated (in ``workers`` processes when > 1) and fly its
    greedy path into ``flight/{variant}.json``."""

    if workers > 1:
        train_in_workers(grid, config, out, workers, progress=progress)
    for variant in config.learners():
        folder = out / "train" / variant
        if (folder / "eval.json").is_file():
            evaluation = read_eval(folder / "eval.json")
        else:
            evaluation = train_learner(
                grid, config.train_config(variant), folder, progress=progress
            )
        write_compare_flights(
            out / "flight" / f"{variant}.json", fly_learner(grid, evaluation, config.flight)
        )


def _evaluate_generalist(generalist: str | Path, config: CompareConfig, out: Path) -> None:
    """The generalist's policy on held-out random maps beside this run's one-map ``proposed``
    (when it has one): ``generalist.json`` and ``.png``."""
    from uavnav.jobs.held_out import evaluate_checkpoint, write_evaluation

    one_map = out / "train" / "proposed"
    baseline = one_map if (one_map / "eval.json").is_file() else None
    result = evaluate_checkpoint(generalist, None, config.generalist_maps, baseline=baseline)
    write_evaluation(result, out / "generalist.json")
