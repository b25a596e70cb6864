"""TOML files in (configurations, presets, grids, missions, mappings): one reader, one set of messages.

tomllib on Python ≥ 3.11, the tomli package before.
"""

from __future__ import annotations

from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

TOMLDecodeError = tomllib.TOMLDecodeError
loads = tomllib.loads


def read(path, what: str, error: type[Exception] = ValueError, hint: str = "") -> dict:
    """The TOML file at `path` as a dict. A missing or malformed file raises `error` naming `what` and the
    file ("mission file m.toml does not exist", "... is not valid TOML: ..."), `hint` appended to the first."""
    p = Path(path)
    if not p.is_file():
        raise error(f"{what} {p} does not exist{hint}")
    try:
        return tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise error(f"{what} {p} is not valid TOML: {exc}") from None
