"""The canvas every PNG of the report is drawn on: a fixed size, saved at a fixed DPI.

Every figure has a fixed size (:data:`~uavnav.report.style.FIGSIZE`) at
:data:`~uavnav.report.style.DPI`, so its pixel size is known (a test checks it), and is written
atomically, so a report never links to a half-written PNG.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from uavnav.io import atomic_path
from uavnav.report.style import DPI, FIGSIZE


def new_figure(kind: str) -> Figure:
    """An empty figure of ``kind``'s size (a key of FIGSIZE), laid out by constrained layout."""
    return plt.figure(figsize=FIGSIZE[kind], dpi=DPI, layout="constrained")


def save_figure(fig: Figure, path: Path) -> Path:
    """Save at the fixed DPI (no tight bbox, so the pixel size is the figure size) and close."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=DPI, format="png", facecolor="white")
    plt.close(fig)
    return path
