"""One look for every figure, animation and viewer: learner colours, reference styles, sizes.

Colours are fixed per learner name so that ``proposed`` is the same red in a PNG, the GIF and the
HTML viewer; a name not in :data:`PALETTE` gets a further colour chosen from its CRC32, so it is
the same across runs and processes (Python's ``hash`` is salted per process).
"""

from __future__ import annotations

import zlib

#: Colour of each known learner (the paper's four, then our ablations).
PALETTE: dict[str, str] = {
    "dqn": "#1f77b4",
    "dqn-er": "#ff7f0e",
    "dqn-rs": "#2ca02c",
    "proposed": "#d62728",
    "proposed-no-per": "#9467bd",
    "proposed-no-l2": "#8c564b",
    "proposed-no-tiebreak": "#e377c2",
}

#: Colours handed to learners not in :data:`PALETTE`.
EXTRA_COLORS: tuple[str, ...] = (
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
    "#393b79",
    "#637939",
    "#8c6d31",
    "#843c39",
    "#7b4173",
)

#: The learners the paper compares, in its order; ``proposed`` is the one the claims are about.
PAPER_LEARNERS: tuple[str, ...] = ("dqn", "dqn-er", "dqn-rs", "proposed")

#: Label, colour and line style of the planner references.
REFERENCES: dict[str, dict[str, str]] = {
    "astar": {"label": "A* (6-connected)", "color": "#000000", "linestyle": "--"},
    "anyangle": {"label": "any-angle", "color": "#555555", "linestyle": ":"},
    "rule": {"label": "rule only", "color": "#b8860b", "linestyle": "-."},
    "rule_memory": {"label": "rule + visit memory", "color": "#8b5a00", "linestyle": "-."},
}

OBSTACLE_COLOR = "#8a8a8a"
START_COLOR = "#ffffff"
GOAL_COLOR = "#ffd700"

#: Dots per inch of every PNG; sizes below are in inches, so pixels = size × DPI.
DPI = 100
FIGSIZE: dict[str, tuple[float, float]] = {
    "views": (16.0, 5.6),
    "curves": (15.0, 8.0),
    "top_view": (8.5, 7.5),
    "lengths": (10.0, 6.0),
    "animation": (6.4, 5.2),
}
ANIMATION_DPI = 80


def learner_color(name: str) -> str:
    """The learner's colour: fixed for known names, deterministic from the name otherwise."""
    if name in PALETTE:
        return PALETTE[name]
    return EXTRA_COLORS[zlib.crc32(name.encode()) % len(EXTRA_COLORS)]


def learner_order(names: list[str] | tuple[str, ...] | set[str]) -> list[str]:
    """Known learners in palette order first (paper's four, then ablations), then the rest A–Z."""
    known = [n for n in PALETTE if n in names]
    return known + sorted(n for n in names if n not in PALETTE)


def pixel_size(kind: str, dpi: int = DPI) -> tuple[int, int]:
    """(width, height) in pixels of a figure of ``kind`` saved at ``dpi``."""
    w, h = FIGSIZE[kind]
    return round(w * dpi), round(h * dpi)
