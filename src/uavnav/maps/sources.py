"""Resolve a map argument (preset name or file path) to a :class:`GridMap`."""

from __future__ import annotations

from pathlib import Path

from uavnav.errors import MapError
from uavnav.maps.grid import GridMap
from uavnav.maps.presets import PRESETS, preset


def load_map(spec: str | Path) -> GridMap:
    """A preset name (``paper``) or a ``.npz`` map file."""
    text = str(spec)
    if text in PRESETS:
        return preset(text)
    path = Path(text)
    if path.suffix == ".npz":
        return GridMap.load(path)
    raise MapError(
        f"cannot read map {text!r}: expected a preset name {sorted(PRESETS)} or a .npz file"
    )
