"""Save and restore a whole training state (networks, optimiser, buffer, keys, metrics).

The state pytree's leaves go into one ``.npz`` in flattening order; restoring checks every
leaf's shape and dtype against a freshly initialised state of the same config, so a checkpoint
from another config is refused instead of silently misread.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, TypeVar

import jax
import numpy as np

from uavnav.errors import RunFolderError
from uavnav.io import atomic_path

T = TypeVar("T")


def save_state(path: str | os.PathLike[str], state: object) -> Path:
    """Write the state's leaves atomically."""
    leaves = jax.tree.leaves(state)
    arrays = {f"leaf_{i:04d}": np.asarray(leaf) for i, leaf in enumerate(leaves)}
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        np.savez(handle, **arrays)
    return Path(path)


def load_state(path: str | os.PathLike[str], like: T) -> T:
    """Restore a state saved by :func:`save_state` into the structure of ``like``: a state, or
    its shapes alone (``jax.eval_shape`` of the init), which costs no computation."""
    path = Path(path)
    if not path.is_file():
        raise RunFolderError(f"checkpoint {path} does not exist")
    leaves, treedef = jax.tree.flatten(like)
    try:
        restored: T = _restore(path, leaves, treedef)
        return restored
    except RunFolderError:
        raise
    except Exception as exc:  # numpy raises several types for a corrupt or truncated archive
        raise RunFolderError(f"checkpoint {path} is not a readable .npz archive: {exc}") from exc


def _restore(path: Path, leaves: list[Any], treedef: Any) -> Any:
    with np.load(path) as data:
        if len(data.files) != len(leaves):
            raise RunFolderError(
                f"checkpoint {path} has {len(data.files)} arrays, this config needs {len(leaves)} "
                "(a checkpoint of another config, or of another uavnav version: 0.2.0 changed "
                "the replay layout)"
            )
        restored = []
        for i, leaf in enumerate(leaves):
            arr = data[f"leaf_{i:04d}"]
            dtype = np.dtype(leaf.dtype) if hasattr(leaf, "dtype") else np.asarray(leaf).dtype
            if arr.shape != np.shape(leaf) or arr.dtype != dtype:
                raise RunFolderError(
                    f"checkpoint {path} array {i} is {arr.dtype}{list(arr.shape)}, this config "
                    f"needs {dtype}{list(np.shape(leaf))}"
                )
            restored.append(jax.numpy.asarray(arr))
    return jax.tree.unflatten(treedef, restored)
