"""Layers only look down: no module of src/uavnav imports one of a higher layer.

The order is the pipeline's: a map becomes an MDP, a learner learns it, a planner gives the
reference paths and waypoints, a trajectory is solved through them, flown, exported and
reported. Above the report sit the jobs that join several layers into a run folder, and above
them the command line. The shared base (errors, I/O, config loading, worker processes, the
package root) may be imported from anywhere and imports no layer; run folders (``run_folder``)
know a map's digest, so they sit just above ``maps``.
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
    "run_folder": 2,
    "records": 2,  # the JSON files of a run folder, one module per file kind
    "mdp": 3,
    "learn": 4,
    "plan": 5,
    "trajectory": 6,
    "flight": 7,
    "export": 8,
    "report": 9,
    "jobs": 10,  # one run folder each, joining the layers below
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


def _runtime_imports(path: Path, modules: set[str]) -> set[str]:
    """The uavnav modules ``path`` imports when it runs, at the top or inside a function; those
    under ``if TYPE_CHECKING:`` never run and are left out. ``from uavnav.mdp import core``
    imports the module ``uavnav.mdp.core``; ``from uavnav.maps import GridMap`` the package."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    typing_only = {
        id(inner)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for stmt in node.body
        for inner in ast.walk(stmt)
    }
    found = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            named = [f"{node.module}.{alias.name}" for alias in node.names]
            found |= {n if n in modules else node.module for n in named}
        elif isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
    return {n for n in found if n in modules}


def _import_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` (module → the modules it imports) as a path, or None."""
    done: set[str] = set()
    for root in sorted(graph):
        stack, on_path = [(root, iter(sorted(graph[root])))], [root]
        while stack:
            module, targets = stack[-1]
            target = next(targets, None)
            if target is None:
                stack.pop()
                on_path.pop()
                done.add(module)
            elif target in on_path:
                return [*on_path[on_path.index(target) :], target]
            elif target not in done:
                stack.append((target, iter(sorted(graph.get(target, ())))))
                on_path.append(target)
    return None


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


def test_no_import_cycle() -> None:
    """No uavnav module imports, through others, one that imports it, not even lazily: a job
    and its helper (a sweep and its Ray backend) share a third module instead."""
    paths = {_module_name(p): p for p in SRC.rglob("*.py")}
    graph = {m: _runtime_imports(p, set(paths)) - {m} for m, p in paths.items()}
    cycle = _import_cycle(graph)
    assert cycle is None, "an import cycle: " + " → ".join(cycle or [])


def test_the_cycle_check_finds_a_cycle(tmp_path: Path) -> None:
    """Lazy imports make a cycle as much as top-level ones; typing-only ones do not."""
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("def f():\n    from uavnav.b import g\n")
    b.write_text(
        "from typing import TYPE_CHECKING\nfrom uavnav import a\n"
        "if TYPE_CHECKING:\n    from uavnav.c import C\n"
    )
    modules = {"uavnav", "uavnav.a", "uavnav.b", "uavnav.c"}
    graph = {"uavnav.a": _runtime_imports(a, modules), "uavnav.b": _runtime_imports(b, modules)}
    assert graph == {"uavnav.a": {"uavnav.b"}, "uavnav.b": {"uavnav.a"}}
    assert _import_cycle(graph) == ["uavnav.a", "uavnav.b", "uavnav.a"]
    assert _import_cycle({"uavnav.a": {"uavnav.b"}, "uavnav.b": set()}) is None
