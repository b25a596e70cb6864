"""The stress grid: its keys, their defaults (in one place), its DVL conditions, and its validation.

A grid (TOML; packaged ones in auvsim/stress/grids/) lists maneuvers, DVL
conditions, noise levels and currents. Every key has a default in DEFAULTS;
`load_grid` returns the grid with all of them filled in, so no other module
repeats a default.

Maneuvers are the maneuver library's types (auvsim.guidance.maneuvers), each
flown as a repeating scenario (SCENARIO_MANEUVERS), or a mission of the grid's
own: a table `[missions.NAME]` (start and segments as in a mission file).

DVL conditions are named. Built in: nominal, one_beam and two_beams (beam 1,
beams 1-2 lost for the whole run), random_p05 and random_p20 (each beam lost
per ping with that probability), bursty (Gilbert-Elliott bursts),
outage_<seconds> for any length (all beams, starting at outage_start_s),
near_max_range and steep_terrain (seabeds). A grid may define its own under
`[dvl_conditions.NAME]` with any of: outage_start_s, outage_s, beams (1-based
beam numbers lost during the outage, default all), lost_beams (lost for the
whole run), loss_probability, burst = [p_good_to_bad, p_bad_to_good].
"""

from __future__ import annotations

import dataclasses
import math
from importlib import resources

from auvsim import tomlio
from auvsim.checks import check_kinds
from auvsim.data.labels import LABELS
from auvsim.guidance.maneuvers import MissionError, validate_mission

#: every key of a grid and its default
DEFAULTS = {
    "name": "custom",
    "seed": 0,
    "vehicle": "snapir_a18d",
    "vehicles_per_scenario": 3,
    "duration_s": 300.0,
    "label": "vdot_b",
    "window": 10,
    "maneuvers": None,
    "currents_mps": [0.0],
    "noise_mps": [0.02],
    "conditions": None,
    "full_grid": False,
    "outage_start_s": 150.0,
    "after_outage_s": 20.0,
    "dvl_conditions": {},
    "missions": {},
}
#: the kind of each key (auvsim.checks)
KINDS = {
    "name": "str",
    "seed": "int",
    "vehicle": "str",
    "vehicles_per_scenario": "int",
    "duration_s": "number",
    "label": "str",
    "window": "int",
    "maneuvers": "strs",
    "currents_mps": "numbers",
    "noise_mps": "numbers",
    "conditions": "strs",
    "full_grid": "bool",
    "outage_start_s": "number",
    "after_outage_s": "number",
    "dvl_conditions": "table",
    "missions": "table",
}
#: library maneuvers the harness flies as repeating scenarios (auvsim.stress.scenarios.mission)
SCENARIO_MANEUVERS = ("straight", "heading_change", "zigzag", "figure_eight", "dive", "speed_change")
BUILTIN_CONDITIONS = (
    "nominal",
    "one_beam",
    "two_beams",
    "random_p05",
    "random_p20",
    "bursty",
    "outage_5",
    "outage_30",
    "outage_120",
    "near_max_range",
    "steep_terrain",
)
CUSTOM_CONDITION_KEYS = {"outage_start_s", "outage_s", "beams", "lost_beams", "loss_probability", "burst"}


class GridError(ValueError):
    """A stress grid that cannot be run; the message names the key."""


@dataclasses.dataclass(frozen=True)
class Condition:
    """One DVL condition: beams lost for the whole run (1-based), an outage window [s] of some beams,
    random and bursty beam loss, and the seabed it needs ("nominal", "deep", "canyon")."""

    name: str
    lost_beams: tuple = ()
    outage_start_s: float | None = None
    outage_s: float | None = None
    outage_beams: tuple | str = "all"
    loss_probability: float = 0.0
    burst: tuple | None = None
    seabed: str = "nominal"

    @property
    def is_outage(self) -> bool:
        """An all-beam outage window: the harness scores inside it and after it."""
        return self.outage_s is not None and self.outage_beams == "all"


def packaged_grids() -> list[str]:
    """Names of the grids shipped in auvsim/stress/grids/."""
    return sorted(p.name[:-5] for p in resources.files("auvsim.stress.grids").iterdir() if p.name.endswith(".toml"))


def raw_grid(path=None) -> dict:
    """The grid's TOML as a dict, unvalidated (its `kind` decides which harness runs it)."""
    if path is None or path in packaged_grids():
        return tomlio.loads(resources.files("auvsim.stress.grids").joinpath(f"{path or 'default'}.toml").read_text())
    return tomlio.read(path, "grid file", GridError, f" (packaged grids: {packaged_grids()})")


def _outage_length(name: str) -> float | None:
    if not name.startswith("outage_"):
        return None
    try:
        length = float(name[len("outage_") :])
    except ValueError:
        return None
    return length if math.isfinite(length) and length > 0 else None


def condition(grid: dict, name: str) -> Condition:
    """The Condition a (validated) grid means by `name`."""
    dur, t0 = float(grid["duration_s"]), float(grid["outage_start_s"])
    if name in grid["dvl_conditions"]:
        c = grid["dvl_conditions"][name]
        beams = c.get("beams", "all")
        return Condition(
            name,
            lost_beams=tuple(c.get("lost_beams", ())),
            outage_start_s=float(c.get("outage_start_s", t0)) if "outage_s" in c else None,
            outage_s=float(c["outage_s"]) if "outage_s" in c else None,
            outage_beams=beams if beams == "all" else tuple(beams),
            loss_probability=float(c.get("loss_probability", 0.0)),
            burst=tuple(c["burst"]) if "burst" in c else None,
        )
    fixed = {
        "nominal": Condition("nominal"),
        "one_beam": Condition("one_beam", lost_beams=(1,)),
        "two_beams": Condition("two_beams", lost_beams=(1, 2)),
        "random_p05": Condition("random_p05", loss_probability=0.05),
        "random_p20": Condition("random_p20", loss_probability=0.2),
        "bursty": Condition("bursty", burst=(0.05, 0.2)),
        "near_max_range": Condition("near_max_range", seabed="deep"),
        "steep_terrain": Condition("steep_terrain", seabed="canyon"),
    }
    if name in fixed:
        return fixed[name]
    length = _outage_length(name)
    if length is None:
        raise GridError(
            f"grid.conditions: unknown {name!r} (built in: {list(BUILTIN_CONDITIONS)}, any outage_<s>, "
            f"or define it under [dvl_conditions.{name}])"
        )
    if t0 + length > dur:
        raise GridError(f"grid.conditions: {name} starting at {t0:g} s does not fit in duration_s = {dur:g}")
    return Condition(name, outage_start_s=t0, outage_s=length)


def _is_number(v) -> bool:
    """A finite int or float (TOML booleans are not numbers)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _positive(grid, key, integer=False):
    v = grid[key]
    if not _is_number(v) or v <= 0 or (integer and int(v) != v):
        raise GridError(f"grid.{key}: expected a positive {'integer' if integer else 'number'}, got {v!r}")


def _check_custom(name: str, c, grid: dict) -> None:
    where = f"grid.dvl_conditions.{name}"
    if not isinstance(c, dict):
        raise GridError(f"{where}: expected a table")
    unknown = sorted(set(c) - CUSTOM_CONDITION_KEYS)
    if unknown:
        raise GridError(f"{where}: unknown key(s) {unknown} (known: {sorted(CUSTOM_CONDITION_KEYS)})")
    for key in ("beams", "lost_beams"):
        b = c.get(key, [])
        if key == "beams" and b == "all":
            continue
        if (
            not isinstance(b, list)
            or not all(isinstance(x, int) and not isinstance(x, bool) and 1 <= x <= 4 for x in b)
            or len(set(b)) != len(b)
        ):
            raise GridError(f"{where}.{key}: expected a list of distinct beam numbers 1-4, got {b!r}")
    if "beams" in c and "outage_s" not in c:
        raise GridError(f"{where}.beams: give outage_s, the length of the outage of these beams")
    dur = float(grid["duration_s"])
    if "outage_s" in c:
        start, length = c.get("outage_start_s", grid["outage_start_s"]), c["outage_s"]
        for key, v in (("outage_start_s", start), ("outage_s", length)):
            if not _is_number(v) or v < 0:
                raise GridError(f"{where}.{key}: expected a non-negative number, got {v!r}")
        if length <= 0 or start + length > dur:
            raise GridError(
                f"{where}: an outage of {length} s starting at {start} s does not fit in duration_s = {dur:g}"
            )
    p = c.get("loss_probability", 0.0)
    if not _is_number(p) or not 0.0 <= p < 1.0:
        raise GridError(f"{where}.loss_probability: expected a number in [0, 1), got {p!r}")
    if "burst" in c:
        b = c["burst"]
        if not (isinstance(b, list) and len(b) == 2 and all(_is_number(x) and 0 < x <= 1 for x in b)):
            raise GridError(f"{where}.burst: expected [p_good_to_bad, p_bad_to_good], each in (0, 1], got {b!r}")


def load_grid(path=None) -> dict:
    """A validated grid (every key filled in from DEFAULTS) from a TOML file or a packaged grid's name."""
    return validate_grid(raw_grid(path))


def validate_grid(raw: dict) -> dict:
    """A grid's TOML dict checked key by key (GridError naming the key) and filled in from DEFAULTS."""
    check_kinds(raw, KINDS, "grid", GridError)
    unknown = sorted(set(raw) - set(DEFAULTS))
    if unknown:
        raise GridError(f"grid: unknown key(s) {unknown} (known: {sorted(DEFAULTS)})")
    grid = {**DEFAULTS, **raw}
    for key in ("duration_s", "outage_start_s", "after_outage_s"):
        _positive(grid, key)
    for key in ("vehicles_per_scenario", "window"):
        _positive(grid, key, integer=True)
    if grid["label"] not in LABELS:
        raise GridError(f"grid.label: one of {sorted(LABELS)}, got {grid['label']!r}")
    for name, m in grid["missions"].items():
        try:
            validate_mission(m)
        except MissionError as exc:
            raise GridError(f"grid.missions.{name}: {exc}") from None
    known = list(SCENARIO_MANEUVERS) + list(grid["missions"])
    bad = sorted(set(grid["maneuvers"] or []) - set(known))
    if bad or not grid["maneuvers"]:
        raise GridError(f"grid.maneuvers: unknown {bad} (known: {known}; a grid may add [missions.NAME])")
    for name, c in grid["dvl_conditions"].items():
        _check_custom(name, c, grid)
    if not grid["conditions"]:
        raise GridError("grid.conditions: give at least one DVL condition")
    for name in grid["conditions"]:
        condition(grid, name)
    return grid
