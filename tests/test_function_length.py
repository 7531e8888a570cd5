"""No function in src/uavnav is over 80 lines (def line to the body's last line, docstring and
nested functions included), so each reads on one screen; a longer one is named here.

``python tests/test_function_length.py`` lists every function with its length, longest first.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "uavnav"
MAX_LINES = 80


def function_lengths(root: Path = SRC) -> list[tuple[int, str]]:
    """(lines, ``path:line name``) of every function and method under ``root``, nested ones
    too."""
    found = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1  # type: ignore[operator]
                where = f"{path.relative_to(root.parent)}:{node.lineno} {node.name}"
                found.append((lines, where))
    return found


def test_no_function_is_over_80_lines() -> None:
    long = sorted((f for f in function_lengths() if f[0] > MAX_LINES), reverse=True)
    assert not long, f"functions over {MAX_LINES} lines (split them): " + "; ".join(
        f"{where} ({lines} lines)" for lines, where in long
    )


def test_the_count_sees_methods_and_nested_functions(tmp_path: Path) -> None:
    body = "\n".join(f"            x{i} = {i}" for i in range(MAX_LINES))
    (tmp_path / "m.py").write_text(f"class A:\n    def f(self):\n        def g():\n{body}\n")
    lengths = dict((where.split()[-1], lines) for lines, where in function_lengths(tmp_path))
    assert lengths == {"f": MAX_LINES + 2, "g": MAX_LINES + 1}


if __name__ == "__main__":
    for lines, where in sorted(function_lengths(), reverse=True)[:20]:
        print(f"{lines:4d}  {where}")
