"""Maneuver library as a registry, and missions composed of maneuvers (flown by fleet.MissionController).

A mission is plain data (a dict, or TOML: see load_missions):

    {"start": {"speed_mps": 1.5, "depth_m": 10, "heading_deg": 0},
     "segments": [{"type": "straight", "duration_s": 60},
                  {"type": "zigzag", "rudder_deg": 10, "switch_deg": 10, "duration_s": 120},
                  {"type": "waypoints", "points": [[100, 0], [100, 100]], "duration_s": 150},
                  {"type": "dive", "depth_m": 25, "duration_s": 90}]}

Every segment has a type and duration_s; speed_mps and depth_m may be given on
any segment and otherwise carry over. Each maneuver type is registered once in
MANEUVERS (`@maneuver(...)`): its own fields, its command (heading reference
and rudder override from the segment's state), and how a random mission draws
it; a new type is one decorated function. `random_mission(seed, …)` composes a
mission from the library; the seed fully determines it. Headings are NED yaw
angles [deg], depths NED z [m], waypoint positions NED north/east [m] relative
to where the vehicle starts its mission.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from typing import Callable

import numpy as np

from auvsim import tomlio
from auvsim.checks import check_kinds

COMMON = {"duration_s": (None, "s"), "speed_mps": ("carry", "m/s"), "depth_m": ("carry", "m")}


@dataclasses.dataclass(frozen=True)
class Maneuver:
    """A maneuver type. fields: name -> (default, unit), default None = required, "hold" = keep the
    heading reached; command(state, segment, ts, yaw, pos_ne) -> (heading [rad], rudder override [rad]
    or NaN); draw(rng, plan, segment) fills a random mission's segment (None: never drawn at random);
    check(segment, depth_before, where) refuses impossible segments; parse: field -> parser for
    fields that are not numbers; in_default: drawn by a random mission that names no maneuvers
    (types added later are not, so default missions stay what they were)."""

    fields: dict
    command: Callable
    draw: Callable | None = None
    check: Callable | None = None
    parse: dict = dataclasses.field(default_factory=dict)
    in_default: bool = True


#: maneuver type -> Maneuver
MANEUVERS: dict[str, Maneuver] = {}


def maneuver(name: str, fields: dict | None = None, draw=None, check=None, parse=None, in_default=True):
    """Register the decorated command as maneuver type `name` (see Maneuver)."""

    def register(command):
        if name in MANEUVERS:
            raise ValueError(f"maneuver type {name!r} is already registered")
        MANEUVERS[name] = Maneuver(dict(fields or {}), command, draw, check, dict(parse or {}), in_default)
        return command

    return register


def random_kinds(default_only: bool = False) -> list[str]:
    """The maneuver types a random mission may draw (those with a draw rule), in registration order;
    default_only: those drawn when a mission names none."""
    return [k for k, m in MANEUVERS.items() if m.draw is not None and (m.in_default or not default_only)]


class MissionError(ValueError):
    """A mission or segment is malformed; the message names the field."""


def validate_mission(mission: dict, max_depth_m: float = 3000.0) -> dict:
    """Check a mission and return a normalised deep copy (all defaults filled in)."""
    if not isinstance(mission, dict):
        raise MissionError(f"mission must be a table/dict, got {type(mission).__name__}")
    unknown = set(mission) - {"start", "segments", "name"}
    if unknown:
        raise MissionError(f"mission: unknown key(s) {sorted(unknown)}")
    check_kinds(mission, {"name": "str", "start": "table", "segments": None}, "mission", MissionError)
    start = dict(mission.get("start", {}))
    for k in set(start) - {"speed_mps", "depth_m", "heading_deg"}:
        raise MissionError(f"mission.start: unknown key {k!r}")
    speed = _num(start.get("speed_mps", 1.5), "start.speed_mps", 0.05, 5.0)
    depth = _num(start.get("depth_m", 10.0), "start.depth_m", 0.0, max_depth_m)
    heading = _num(start.get("heading_deg", 0.0), "start.heading_deg", -360.0, 360.0)
    segs = mission.get("segments")
    if not isinstance(segs, list) or not segs:
        raise MissionError("mission.segments must be a non-empty list")
    out = []
    for i, seg in enumerate(segs):
        where = f"segments[{i}]"
        if not isinstance(seg, dict) or "type" not in seg:
            raise MissionError(f"{where}: needs a 'type' (one of {sorted(MANEUVERS)})")
        check_kinds(seg, {"type": "str"}, where, MissionError)
        kind = seg["type"]
        if kind not in MANEUVERS:
            raise MissionError(f"{where}.type: unknown maneuver {kind!r} (known: {sorted(MANEUVERS)})")
        man = MANEUVERS[kind]
        fields = {**COMMON, **man.fields}
        unknown = set(seg) - set(fields) - {"type"}
        if unknown:
            raise MissionError(f"{where} ({kind}): unknown field(s) {sorted(unknown)}")
        s = {"type": kind}
        for name, (default, _unit) in fields.items():
            if name in seg and name in man.parse:
                s[name] = man.parse[name](seg[name], f"{where}.{name}")
            elif name in seg and not (default == "hold" and seg[name] in (None, "hold")):
                lo, hi = _RANGES.get(name, (-1e9, 1e9))
                s[name] = _num(seg[name], f"{where}.{name}", lo, hi)
            elif default is None:
                raise MissionError(f"{where} ({kind}): missing field {name!r}")
            elif default == "carry":
                s[name] = speed if name == "speed_mps" else depth
            else:
                s[name] = None if default == "hold" else default
        if man.check is not None:
            man.check(s, depth, where)
        speed, depth = s["speed_mps"], s["depth_m"]
        out.append(s)
    return {
        "name": str(mission.get("name", "mission")),
        "start": {
            "speed_mps": float(start.get("speed_mps", 1.5)),
            "depth_m": float(start.get("depth_m", 10.0)),
            "heading_deg": heading,
        },
        "segments": out,
    }


_RANGES = {
    "duration_s": (1e-3, 1e6),
    "speed_mps": (0.05, 5.0),
    "depth_m": (0.0, 3000.0),
    "heading_deg": (-360.0, 360.0),
    "rudder_deg": (-45.0, 45.0),
    "switch_deg": (0.5, 90.0),
    "delta_deg": (-360.0, 360.0),
    "leg_s": (1.0, 1e5),
    "turn_rate_degps": (0.1, 30.0),
    "rate_degps": (-30.0, 30.0),
    "lookahead_m": (0.1, 1e4),
    "radius_m": (0.1, 1e4),
}


def _num(x, where, lo, hi):
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise MissionError(f"{where}: expected a finite number, got {x!r}")
    if not lo <= x <= hi:
        raise MissionError(f"{where}: {x} is outside [{lo}, {hi}]")
    return float(x)


def load_missions(path) -> list[dict]:
    """The missions of a TOML mission file: the file is one mission (start, segments) or holds a list
    of them as [[missions]] tables. Each is validated; errors name the file and the mission."""
    p = path
    raw = tomlio.read(path, "mission file", MissionError)
    missions = raw["missions"] if set(raw) == {"missions"} else [raw]
    if not isinstance(missions, list) or not missions:
        raise MissionError(f"mission file {p}: [[missions]] must be a non-empty list of missions")
    out = []
    for i, m in enumerate(missions):
        try:
            out.append(validate_mission(m))
        except MissionError as exc:
            raise MissionError(
                f"mission file {p}" + (f", missions[{i}]" if len(missions) > 1 else "") + f": {exc}"
            ) from None
    return out


def mission_duration(mission: dict) -> float:
    """Total duration [s] of a (validated) mission."""
    return float(sum(s["duration_s"] for s in mission["segments"]))


@dataclasses.dataclass
class _Plan:
    """What a random mission carries from segment to segment while it is drawn."""

    speed: float
    depth: float
    speed_range: tuple
    depth_range: tuple


def random_mission(
    seed: int, duration_s: float, speed_range=(1.0, 2.5), depth_range=(5.0, 40.0), kinds=None, segment_s=(30.0, 120.0)
) -> dict:
    """A mission of random maneuvers (kinds: default random_kinds(default_only=True)) filling
    duration_s [s]; the seed fully determines it."""
    kinds = tuple(random_kinds(default_only=True) if kinds is None else kinds)
    bad = [k for k in kinds if k not in MANEUVERS or MANEUVERS[k].draw is None]
    if bad:
        raise MissionError(f"maneuvers {bad} cannot be drawn at random (those that can: {sorted(random_kinds())})")
    rng = np.random.default_rng(seed)
    speed = float(rng.uniform(*speed_range))
    depth = float(rng.uniform(*depth_range))
    start = {
        "speed_mps": round(speed, 3),
        "depth_m": round(depth, 2),
        "heading_deg": round(float(rng.uniform(-180, 180)), 1),
    }
    plan = _Plan(speed, depth, tuple(speed_range), tuple(depth_range))
    segs, t = [], 0.0
    while t < duration_s - 1e-9:
        dur = float(min(rng.uniform(*segment_s), duration_s - t))
        kind = str(rng.choice(kinds))
        seg = {"type": kind, "duration_s": round(dur, 3)}
        MANEUVERS[kind].draw(rng, plan, seg)
        segs.append(seg)
        t += dur
    return validate_mission({"name": f"random-{seed}", "start": start, "segments": segs})


def _wrap(a: float) -> float:
    """frames.wrap_angle for one float (the same operations, without numpy's per-call cost)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


class MissionGuidance:
    """Turns one vehicle's mission into autopilot targets as time goes on."""

    def __init__(self, mission: dict):
        self.mission = validate_mission(mission)
        self.segments = self.mission["segments"]
        self.starts = np.concatenate([[0.0], np.cumsum([s["duration_s"] for s in self.segments])])
        self._starts = self.starts.tolist()  # for bisect: called per vehicle at every control step
        self.index = -1
        self.heading = math.radians(self.mission["start"]["heading_deg"])
        self._yaw_prev = None
        self._yaw_acc = 0.0
        self.origin_ne = None

    @property
    def duration_s(self) -> float:
        return float(self.starts[-1])

    def targets(self, t: float, yaw: float, pos_ne=None):
        """(speed [m/s], heading [rad], depth [m], rudder override [rad] or NaN) at time t [s], given the
        vehicle's yaw [rad] and its NED north/east position [m] (needed by waypoint segments)."""
        if self._yaw_prev is not None:
            self._yaw_acc += _wrap(yaw - self._yaw_prev)
        self._yaw_prev = yaw
        if pos_ne is not None and self.origin_ne is None:
            self.origin_ne = np.array(pos_ne[:2], float)
        k = bisect.bisect_right(self._starts, t) - 1
        k = min(max(k, 0), len(self.segments) - 1)
        if k != self.index:
            self._enter(k, yaw, pos_ne)
        s = self.segments[k]
        heading, rudder = MANEUVERS[s["type"]].command(self, s, t - self.starts[k], yaw, pos_ne)
        if not math.isnan(rudder):
            self.heading = yaw  # after an open-loop segment, hold the heading reached
        else:
            self.heading = heading
        return s["speed_mps"], heading, s["depth_m"], rudder

    @property
    def yaw_change_deg(self) -> float:
        """Yaw turned since the segment began [deg], unwrapped (positive to starboard)."""
        return math.degrees(self._yaw_acc - self.seg_yaw0)

    def _enter(self, k: int, yaw: float, pos_ne=None):
        self.index = k
        self.seg_heading0 = self.heading
        self.seg_yaw0 = self._yaw_acc
        self.zig_sign = 1
        self.leg = 0
        self.leg_from = None if pos_ne is None else np.array(pos_ne[:2], float)


# ------------------------------------------------------------------ the library
def _hold(g, s, ts, yaw, pos):
    return g.heading, math.nan


def _rudder_draw(lo, hi):
    def draw(rng, plan, seg):
        seg["rudder_deg"] = round(float(rng.choice([-1, 1]) * rng.uniform(lo, hi)), 2)

    return draw


@maneuver("straight", {"heading_deg": ("hold", "deg")}, draw=lambda rng, plan, seg: None)
def _straight(g, s, ts, yaw, pos):
    return (math.radians(s["heading_deg"]) if s["heading_deg"] is not None else g.heading), math.nan


@maneuver("turn", {"rudder_deg": (None, "deg")}, draw=_rudder_draw(3, 15))
def _turn(g, s, ts, yaw, pos):
    return g.heading, math.radians(s["rudder_deg"])


def _draw_heading_change(rng, plan, seg):
    seg["delta_deg"] = round(float(rng.choice([-1, 1]) * rng.uniform(20, 150)), 1)


@maneuver("heading_change", {"delta_deg": (None, "deg")}, draw=_draw_heading_change)
def _heading_change(g, s, ts, yaw, pos):
    return g.seg_heading0 + math.radians(s["delta_deg"]), math.nan


def _draw_zigzag(rng, plan, seg):
    a = float(rng.choice([10.0, 20.0]))
    seg["rudder_deg"], seg["switch_deg"] = a * 0.75 if a > 15 else a, a


@maneuver("zigzag", {"rudder_deg": (10.0, "deg"), "switch_deg": (10.0, "deg")}, draw=_draw_zigzag)
def _zigzag(g, s, ts, yaw, pos):
    """Rudder ±rudder_deg, reversed each time the yaw has turned switch_deg past the segment's start."""
    dev = g.yaw_change_deg
    if g.zig_sign > 0 and dev >= s["switch_deg"]:
        g.zig_sign = -1
    elif g.zig_sign < 0 and dev <= -s["switch_deg"]:
        g.zig_sign = 1
    return g.heading, g.zig_sign * math.radians(s["rudder_deg"])


def _draw_figure_eight(rng, plan, seg):
    seg["rudder_deg"] = round(float(rng.uniform(8, 15)), 2)


@maneuver("figure_eight", {"rudder_deg": (15.0, "deg")}, draw=_draw_figure_eight)
def _figure_eight(g, s, ts, yaw, pos):
    """A full circle to starboard, then one to port, and again."""
    dev = g.yaw_change_deg
    if g.zig_sign > 0 and dev >= 360.0:
        g.zig_sign = -1
    elif g.zig_sign < 0 and dev <= 0.0:
        g.zig_sign = 1
    return g.heading, g.zig_sign * math.radians(s["rudder_deg"])


def _draw_lawnmower(rng, plan, seg):
    seg["leg_s"] = round(float(rng.uniform(20, 60)), 1)


@maneuver("lawnmower", {"leg_s": (None, "s"), "turn_rate_degps": (4.0, "deg/s")}, draw=_draw_lawnmower)
def _lawnmower(g, s, ts, yaw, pos):
    """Straight legs of leg_s alternate between h0 and h0 + 180°; each leg after the first starts with
    a U-turn whose heading reference ramps at turn_rate, to starboard on odd legs, back to port on even."""
    rate = math.radians(s["turn_rate_degps"])
    turn_s = math.pi / rate
    if ts < s["leg_s"]:
        leg, t_leg = 0, 0.0
    else:
        leg = 1 + int((ts - s["leg_s"]) // (s["leg_s"] + turn_s))
        t_leg = (ts - s["leg_s"]) % (s["leg_s"] + turn_s)
    ramp = min(math.pi, rate * t_leg)
    h0 = g.seg_heading0
    if leg == 0:
        return h0, math.nan
    return (h0 + ramp if leg % 2 else h0 + math.pi - ramp), math.nan


def _draw_arc(rng, plan, seg):
    seg["rate_degps"] = round(float(rng.choice([-1, 1]) * rng.uniform(*ARC_RATES_DEGPS)), 3)


#: |rate| [deg/s] a random arc draws: the long gentle arcs of the Snapir sea data (trajectories 1–7
#: hold 0.5–1.3 deg/s for minutes at a time; their yaw-rate series, docs/snapir_fit)
ARC_RATES_DEGPS = (0.5, 1.3)


@maneuver("arc", {"rate_degps": (None, "deg/s")}, draw=_draw_arc, in_default=False)
def _arc(g, s, ts, yaw, pos):
    """A steady turn under heading control: the heading reference turns at rate_degps (positive to
    starboard) from the heading held when the segment begins."""
    return g.seg_heading0 + math.radians(s["rate_degps"]) * ts, math.nan


def _depth_draw(kind):
    def draw(rng, plan, seg):
        lo, hi = plan.depth_range
        if kind == "dive" and plan.depth < hi - 1:
            plan.depth = float(rng.uniform(plan.depth + 1, hi))
        elif kind == "climb" and plan.depth > lo + 1:
            plan.depth = float(rng.uniform(lo, plan.depth - 1))
        else:
            seg["type"] = "straight"
        seg["depth_m"] = round(plan.depth, 2)

    return draw


def _check_dive(s, depth, where):
    if s["depth_m"] <= depth:
        raise MissionError(f"{where}.depth_m: a dive must go deeper than {depth} m")


def _check_climb(s, depth, where):
    if s["depth_m"] >= depth:
        raise MissionError(f"{where}.depth_m: a climb must go shallower than {depth} m")


maneuver("dive", draw=_depth_draw("dive"), check=_check_dive)(_hold)
maneuver("climb", draw=_depth_draw("climb"), check=_check_climb)(_hold)


def _draw_speed_change(rng, plan, seg):
    plan.speed = float(rng.uniform(*plan.speed_range))
    seg["speed_mps"] = round(plan.speed, 3)


maneuver("speed_change", draw=_draw_speed_change)(_hold)


def _parse_points(value, where):
    if not isinstance(value, list) or not value:
        raise MissionError(f"{where}: expected a non-empty list of [north, east] positions in m")
    out = []
    for i, p in enumerate(value):
        if not isinstance(p, (list, tuple)) or len(p) != 2:
            raise MissionError(f"{where}[{i}]: expected [north, east] in m, got {p!r}")
        out.append([_num(p[0], f"{where}[{i}][0]", -1e6, 1e6), _num(p[1], f"{where}[{i}][1]", -1e6, 1e6)])
    return out


@maneuver(
    "waypoints",
    {"points": (None, "m"), "lookahead_m": (10.0, "m"), "radius_m": (5.0, "m")},
    parse={"points": _parse_points},
)
def _waypoints(g, s, ts, yaw, pos):
    """Line-of-sight path following through `points` (NED north/east [m] from the mission's start
    position): on the leg from the previous point P to the next Q, with path angle π = atan2(ΔE, ΔN)
    and cross-track error e (positive to starboard of the path), the heading reference is
    π − atan(e / lookahead_m) (Fossen 2021, lookahead-based LOS steering). A point counts as reached
    within radius_m or once the vehicle passes the perpendicular at Q; after the last, the heading
    of the last leg is held."""
    if pos is None:
        raise MissionError("a waypoints segment needs the vehicle position (MissionController passes it)")
    pts = np.asarray(s["points"], float) + g.origin_ne
    here = np.asarray(pos[:2], float)
    while g.leg < len(pts):
        q = pts[g.leg]
        p = g.leg_from if g.leg == 0 else pts[g.leg - 1]
        d = q - p
        length = float(np.hypot(*d))
        along = float(np.dot(here - p, d) / length) if length > 0 else 0.0
        if np.hypot(*(q - here)) > s["radius_m"] and along < length:
            break
        g.leg += 1
    if g.leg >= len(pts):
        last = pts[-1] - (pts[-2] if len(pts) > 1 else g.leg_from)
        return (math.atan2(last[1], last[0]) if np.hypot(*last) > 0 else g.heading), math.nan
    path = math.atan2(d[1], d[0])
    cross = -(here[0] - p[0]) * math.sin(path) + (here[1] - p[1]) * math.cos(path)
    return path - math.atan(cross / s["lookahead_m"]), math.nan
