"""What a config class says about itself: its fields' docstrings and defaults, and the
commented YAML that ``uavnav config KIND`` prints from them.

Help texts and the printed YAML read defaults and meanings from the dataclass itself, the one
place they are stored, so neither can drift from the config that is actually loaded.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import itertools
import textwrap
from typing import Any

import yaml

from uavnav.config.convert import to_dict


def field_docs(cls: type) -> dict[str, str]:
    """Docstrings of a dataclass's fields (the string literal after each field)."""
    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        return {}

    tree = ast.parse(textwrap.dedent(source))
    docs: dict[str, str] = {}
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    for node, nxt in itertools.pairwise(body):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(nxt, ast.Expr)
            and isinstance(nxt.value, ast.Constant)
            and isinstance(nxt.value.value, str)
        ):
            docs[node.target.id] = " ".join(nxt.value.value.split())
    return docs


def field_default(cls: type, name: str) -> Any:
    """The default of field ``name`` of dataclass ``cls``: what help texts show, read from the
    one place it is stored."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            if f.default is not dataclasses.MISSING:
                return f.default
            if f.default_factory is not dataclasses.MISSING:
                return f.default_factory()
            break
    raise KeyError(f"{cls.__name__} has no field {name!r} with a default")


def commented_yaml(obj: Any, indent: int = 0, *, derived_from: Any = None) -> str:
    """A config dataclass as YAML with each field's docstring as a comment above it: a file
    that can be edited and passed back with ``--config``.

    A field the class names in ``derived_fields`` (a ``TrainConfig``'s ``learner``, which the
    variant's name fills) shows as values only where it differs from what would be derived
    (``derived_from``); the rest are commented out, so the file holds one truth: change the
    variant and its switches follow, uncomment a line to set that value yourself.
    """

    pad = "  " * indent
    docs = field_docs(type(obj))
    derived = getattr(type(obj), "derived_fields", ())
    lines: list[str] = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        doc = docs.get(f.name, "")
        for line in textwrap.wrap(doc, width=96 - len(pad), break_on_hyphens=False):
            lines.append(f"{pad}# {line}")
        if dataclasses.is_dataclass(value):
            inner = getattr(derived_from, f.name, None)
            if f.name in derived:
                inner = getattr(dataclasses.replace(obj, **{f.name: None}), f.name)
            lines.append(f"{pad}{f.name}:")
            lines.append(commented_yaml(value, indent + 1, derived_from=inner))
        else:
            same = derived_from is not None and getattr(derived_from, f.name) == value
            item = {f.name: to_dict(value)}
            dumped = yaml.safe_dump(item, default_flow_style=True, width=10**6).strip()
            lines.append(f"{pad}{'# ' if same else ''}{dumped[1:-1]}")  # no outer braces
    return "\n".join(lines)
