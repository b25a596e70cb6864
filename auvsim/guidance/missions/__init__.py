"""Example mission files shipped with auvsim (TOML, the format of guidance.maneuvers): survey (a
lawnmower and a waypoint return), box (a square of waypoints flown twice: a waypoint loop),
descent_spiral (a steady turn descending, then climbing), figure_eight (a straight run, then
figure-eights) and dive_profile (descend, zigzag at depth, climb with a speed change). `auvsim generate --mission
NAME` flies one by name; copy one as the start of your own."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def examples() -> list[str]:
    """The names of the shipped example missions."""
    return sorted(p.name[:-5] for p in resources.files(__name__).iterdir() if p.name.endswith(".toml"))


def mission_path(spec: str) -> Path:
    """A mission file: `spec` itself when it is a path that exists or names a .toml file, else the
    shipped example of that name (FileNotFoundError listing the examples when there is none)."""
    p = Path(spec)
    if p.exists() or p.suffix == ".toml" or len(p.parts) > 1:
        return p
    if spec in examples():
        return Path(str(resources.files(__name__).joinpath(f"{spec}.toml")))
    raise FileNotFoundError(f"mission {spec!r}: no such file, and not an example mission ({', '.join(examples())})")
