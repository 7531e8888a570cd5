"""``uavnav compare``: the paper's experiment on one map, flown and reported."""

from __future__ import annotations

import typer

from uavnav.maps import load_map


def compare(
    map_spec: str = typer.Argument("paper", metavar="MAP", help="Preset name or map file."),
    seeds: int = typer.Option(3, "--seeds", "-k", help="Seeds 0..K-1, shared by every learner."),
    episodes: int = typer.Option(1500, "--episodes", "-n", help="Training episodes per seed."),
    out: str = typer.Option("runs/compare", "--out", "-o", help="Run folder to write."),
    ablations: bool = typer.Option(
        False, "--ablations", help="Also run proposed without PER, without L2, without tie-break."
    ),
    variants: str = typer.Option(
        "dqn,dqn-er,dqn-rs,proposed", "--variants", help="Comma-separated learners to compare."
    ),
    config: str | None = typer.Option(None, "--config", "-c", help="YAML file of config values."),
    set_: list[str] = typer.Option(
        [], "--set", help="Override a config field, e.g. --set learner.gamma=0.95 (repeatable)."
    ),
    resume: bool = typer.Option(False, "--resume", help="Continue the interrupted run in --out."),
    force: bool = typer.Option(False, "--force", help="Overwrite an existing run in --out."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show progress bars."),
) -> None:
    """Train all learners with the same seeds, fly their greedy paths, write figures and report."""
    from uavnav.compare import CompareConfig
    from uavnav.compare import compare as run_compare
    from uavnav.config import load_config
    from uavnav.errors import ConfigError

    if seeds < 1:
        raise ConfigError(f"--seeds must be ≥ 1, got {seeds}")
    names = [v.strip() for v in variants.split(",") if v.strip()]
    base = {
        "episodes": episodes,
        "seeds": list(range(seeds)),
        "variants": names,
        "ablations": ablations,
    }
    cfg = load_config(CompareConfig, config, set_, base=base)
    grid = load_map(map_spec)
    folder = run_compare(grid, cfg, out, resume=resume, force=force, progress=progress)
    typer.echo(f"wrote {folder}/report.md, {folder}/report.html, figures in {folder}/figures")
