"""Layers only look down: no module of src/uavnav imports one of a higher layer.

The order is the pipeline's: a map becomes an MDP, a learner learns it, a planner gives the
reference paths and waypoints, a trajectory is solved through them, flown, exported and
reported. Above the report sit the jobs that join several layers into a run folder, and above
them the command line. The shared base (errors, I/O, config loading, worker processes, the
package root) may be imported from anywhere and imports no layer; run folders (``runs``) know a
map's digest, so they sit just above ``maps``.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "uavnav"

#: Rank of each top-level module or package of uavnav: an import may only go to an equal or a
#: lower rank.
LAYERS: dict[str, int] = {
    "": 0,  # the package root (__version__)
    "errors": 0,
    "io": 0,
    "config": 0,
    "workers": 0,
    "maps": 1,
    "runs": 2,
    "records": 2,  # the JSON files of a run folder, one module per file kind
    "mdp": 3,
    "learn": 4,
    "plan": 5,
    "trajectory": 6,
    "flight": 7,
    "export": 8,
    "report": 9,
    # jobs: one run folder each, joining the layers below
    "train_run": 10,
    "compare": 10,
    "compare_unknown": 10,
    "sweep": 10,
    "sweep_ray": 10,
    "generalisation": 10,
    "flight_folder": 10,
    "navigate": 10,
    "cli": 11,
}


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    name = ".".join(("uavnav", *parts))
    return name.removesuffix(".__init__")


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _imports(path: Path) -> list[tuple[str, int]]:
    """(module, line) of every uavnav import in ``path``, lazy ones inside functions included."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        else:
            continue
        found += [(n, node.lineno) for n in names if n == "uavnav" or n.startswith("uavnav.")]
    return found


def test_every_top_level_module_has_a_layer() -> None:
    tops = {p.stem for p in SRC.glob("*.py") if p.stem != "__init__"}
    tops |= {p.name for p in SRC.iterdir() if (p / "__init__.py").is_file()}
    assert tops <= set(LAYERS), f"give {sorted(tops - set(LAYERS))} a layer in LAYERS"


def test_no_module_imports_a_higher_layer() -> None:
    upward = []
    for path in sorted(SRC.rglob("*.py")):
        module = _module_name(path)
        for target, line in _imports(path):
            if LAYERS[_layer(module)] < LAYERS[_layer(target)]:
                upward.append(f"{path.relative_to(SRC.parent)}:{line}: {module} → {target}")
    assert not upward, "imports that go up a layer:\n" + "\n".join(upward)


def test_the_check_sees_lazy_imports(tmp_path: Path) -> None:
    """A function-level import counts as much as one at the top."""
    path = tmp_path / "lazy.py"
    path.write_text("def f():\n    from uavnav.report.png_figure import save_figure\n")
    assert _imports(path) == [("uavnav.report.png_figure", 2)]
