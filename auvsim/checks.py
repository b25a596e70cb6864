"""One validator for the keys of the files a user hands in (grids, missions; configurations through
auvsim.data.config): each key's kind declared once, every value checked before anything runs, the
error naming the file's section and key, the kind expected and the value found.

Kinds: "bool", "int" (whole number, not a bool), "number" (finite int or float, not a bool), "str",
"numbers" / "strs" (non-empty lists of those), "table" (a TOML table), a tuple of kinds (any of
them) and None (any value; the key's own validator checks it).
"""

from __future__ import annotations

import math


def _is(kind, v) -> bool:
    if kind is None:
        return True
    if isinstance(kind, tuple):
        return any(_is(k, v) for k in kind)
    if kind == "bool":
        return isinstance(v, bool)
    if kind == "int":
        return isinstance(v, int) and not isinstance(v, bool)
    if kind == "number":
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if kind == "str":
        return isinstance(v, str)
    if kind == "numbers":
        return isinstance(v, list) and len(v) > 0 and all(_is("number", x) for x in v)
    if kind == "strs":
        return isinstance(v, list) and len(v) > 0 and all(_is("str", x) for x in v)
    if kind == "table":
        return isinstance(v, dict)
    raise ValueError(f"unknown kind {kind!r}")


def _name(kind) -> str:
    names = {
        "bool": "true or false",
        "int": "a whole number",
        "number": "a finite number",
        "str": "a string",
        "numbers": "a non-empty list of numbers",
        "strs": "a non-empty list of strings",
        "table": "a table",
    }
    return " or ".join(_name(k) for k in kind) if isinstance(kind, tuple) else names.get(kind, str(kind))


def check_kinds(raw: dict, spec: dict, where: str, error: type[Exception]) -> None:
    """Every key of `raw` that `spec` declares has a value of its kind; else `error` naming where.key."""
    if not isinstance(raw, dict):
        raise error(f"{where}: expected a table, got {type(raw).__name__} {raw!r}")
    for key, kind in spec.items():
        if key in raw and not _is(kind, raw[key]):
            v = raw[key]
            shown = repr(v) if len(repr(v)) < 60 else repr(v)[:57] + "..."
            raise error(f"{where}.{key}: expected {_name(kind)}, got {type(v).__name__} {shown}")
