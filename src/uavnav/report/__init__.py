"""Report: statistics over seeds, figures, the flight animation, the HTML viewer and the report
built from a finished compare run folder, without training.

The names below load on first use, so a module that needs only ``uavnav.report.config`` (the
command line, a job's config) does not import matplotlib and SciPy's statistics with it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from uavnav.report.config import ReportConfig
    from uavnav.report.report import build_report
    from uavnav.report.summary import summarize

__all__ = ["ReportConfig", "build_report", "summarize"]

_HOMES = {
    "ReportConfig": "uavnav.report.config",
    "build_report": "uavnav.report.report",
    "summarize": "uavnav.report.summary",
}


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        return getattr(importlib.import_module(_HOMES[name]), name)
    raise AttributeError(f"module 'uavnav.report' has no attribute {name!r}")
