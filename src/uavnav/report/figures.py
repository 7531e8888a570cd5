"""The report's PNG figures, in report order: which figure files a report has and their names.

The figures themselves are drawn by :mod:`uavnav.report.training_curves`,
:mod:`uavnav.report.path_figures` and :mod:`uavnav.report.learner_views`; this module only
lists them, so that the report and its tests agree on one set of files.
"""

from __future__ import annotations

from pathlib import Path

from uavnav.records.summary_file import Summary
from uavnav.report.config import ReportConfig
from uavnav.report.learner_views import plot_learner_views
from uavnav.report.path_figures import plot_lengths, plot_top_view
from uavnav.report.run_data import RunData
from uavnav.report.training_curves import plot_curve_comparison, plot_learner_curves


def write_figures(
    run: RunData, summary: Summary, out_dir: Path, config: ReportConfig | None = None
) -> list[Path]:
    """Every figure of the report into ``out_dir``; returns their paths in report order."""
    cfg = config or ReportConfig()
    out_dir = Path(out_dir)
    paths = [
        plot_curve_comparison(run, out_dir / "curves_all.png", cfg),
        plot_top_view(run, out_dir / "top_view.png"),
        plot_lengths(run, summary, out_dir / "lengths.png"),
    ]
    for name in run.learners:
        paths.append(plot_learner_views(run, name, out_dir / f"views_{name}.png", cfg))
        paths.append(plot_learner_curves(run, name, out_dir / f"curves_{name}.png", cfg))
    return paths
