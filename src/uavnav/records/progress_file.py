"""The checkpoint's progress record: ``checkpoints/progress.json``, the episodes every seed has
finished when ``checkpoints/state.npz`` was saved (docs/run-folder.md).

Training writes it beside each checkpoint (:mod:`uavnav.learn.experiment`); a resumed run, a
refused unfinished policy (:mod:`uavnav.learn.policy`), ``compare --workers``' progress bars and
the report's reason for a missing learner read it. An unreadable record is no record: the
readers say "no episode checkpointed" rather than fail, since the file they explain is the
checkpoint beside it.
"""

from __future__ import annotations

import json
from pathlib import Path

from uavnav.io import write_json

#: Where a run folder keeps it.
PROGRESS_FILE = Path("checkpoints") / "progress.json"


def write_progress(path: Path, episodes_done: int) -> None:
    """Write (atomically) that every seed has finished ``episodes_done`` episodes."""
    write_json(path, {"episodes_done": int(episodes_done)})


def read_episodes_done(folder: Path) -> int | None:
    """The episodes ``folder``'s ``checkpoints/progress.json`` records (None: missing, corrupt
    or not an integer)."""
    try:
        done = json.loads((folder / PROGRESS_FILE).read_text()).get("episodes_done")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError):
        return None
    return done if isinstance(done, int) and not isinstance(done, bool) else None
