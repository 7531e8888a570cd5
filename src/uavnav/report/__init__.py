"""Report: statistics over seeds, figures, the flight animation, the HTML viewer and the report
built from a finished compare run folder, without training."""

from uavnav.report.config import ReportConfig
from uavnav.report.report import build_report
from uavnav.report.summary import summarize

__all__ = ["ReportConfig", "build_report", "summarize"]
