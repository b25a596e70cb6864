"""Maneuver library as data, missions composed of maneuvers, and the mission controller.

A mission is plain data (a dict, or TOML):

    {"start": {"speed_mps": 1.5, "depth_m": 10, "heading_deg": 0},
     "segments": [{"type": "straight", "duration_s": 60},
                  {"type": "zigzag", "rudder_deg": 10, "switch_deg": 10, "duration_s": 120},
                  {"type": "dive", "depth_m": 25, "duration_s": 90}]}

Every segment has a type and duration_s; speed_mps and depth_m may be given on
any segment and otherwise carry over. Types and their own fields are in
MANEUVERS. `random_mission(seed, …)` composes a mission from the library; the
seed fully determines it. Headings are NED yaw angles [deg], depths NED z [m].
"""
from __future__ import annotations

import math

import numpy as np

from auvsim import frames
from auvsim.dynamics.world import World
from auvsim.guidance.autopilot import Autopilot

COMMON = {"duration_s": (None, "s"), "speed_mps": ("carry", "m/s"), "depth_m": ("carry", "m")}
#: maneuver type -> its own fields: name -> (default, unit); None = required
MANEUVERS = {
    "straight": {"heading_deg": ("hold", "deg")},  # "hold": keep the heading reached
    "turn": {"rudder_deg": (None, "deg")},
    "heading_change": {"delta_deg": (None, "deg")},
    "zigzag": {"rudder_deg": (10.0, "deg"), "switch_deg": (10.0, "deg")},
    "figure_eight": {"rudder_deg": (15.0, "deg")},
    "lawnmower": {"leg_s": (None, "s"), "turn_rate_degps": (4.0, "deg/s")},
    "dive": {},
    "climb": {},
    "speed_change": {},
}


class MissionError(ValueError):
    """A mission or segment is malformed; the message names the field."""


def validate_mission(mission: dict, max_depth_m: float = 3000.0) -> dict:
    """Check a mission and return a normalised deep copy (all defaults filled in)."""
    if not isinstance(mission, dict):
        raise MissionError(f"mission must be a table/dict, got {type(mission).__name__}")
    unknown = set(mission) - {"start", "segments", "name"}
    if unknown:
        raise MissionError(f"mission: unknown key(s) {sorted(unknown)}")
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
        kind = seg["type"]
        if kind not in MANEUVERS:
            raise MissionError(f"{where}.type: unknown maneuver {kind!r} (known: {sorted(MANEUVERS)})")
        fields = {**COMMON, **MANEUVERS[kind]}
        unknown = set(seg) - set(fields) - {"type"}
        if unknown:
            raise MissionError(f"{where} ({kind}): unknown field(s) {sorted(unknown)}")
        s = {"type": kind}
        for name, (default, _unit) in fields.items():
            if name in seg and not (default == "hold" and seg[name] in (None, "hold")):
                lo, hi = _RANGES.get(name, (-1e9, 1e9))
                s[name] = _num(seg[name], f"{where}.{name}", lo, hi)
            elif default is None:
                raise MissionError(f"{where} ({kind}): missing field {name!r}")
            elif default == "carry":
                s[name] = speed if name == "speed_mps" else depth
            else:
                s[name] = None if default == "hold" else default
        if kind == "dive" and s["depth_m"] <= depth:
            raise MissionError(f"{where}.depth_m: a dive must go deeper than {depth} m")
        if kind == "climb" and s["depth_m"] >= depth:
            raise MissionError(f"{where}.depth_m: a climb must go shallower than {depth} m")
        speed, depth = s["speed_mps"], s["depth_m"]
        out.append(s)
    return {"name": str(mission.get("name", "mission")),
            "start": {"speed_mps": float(start.get("speed_mps", 1.5)),
                      "depth_m": float(start.get("depth_m", 10.0)), "heading_deg": heading},
            "segments": out}


_RANGES = {"duration_s": (1e-3, 1e6), "speed_mps": (0.05, 5.0), "depth_m": (0.0, 3000.0),
           "heading_deg": (-360.0, 360.0), "rudder_deg": (-45.0, 45.0), "switch_deg": (0.5, 90.0),
           "delta_deg": (-360.0, 360.0), "leg_s": (1.0, 1e5), "turn_rate_degps": (0.1, 30.0)}


def _num(x, where, lo, hi):
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise MissionError(f"{where}: expected a finite number, got {x!r}")
    if not lo <= x <= hi:
        raise MissionError(f"{where}: {x} is outside [{lo}, {hi}]")
    return float(x)


def mission_duration(mission: dict) -> float:
    """Total duration [s] of a (validated) mission."""
    return float(sum(s["duration_s"] for s in mission["segments"]))


def random_mission(seed: int, duration_s: float, speed_range=(1.0, 2.5), depth_range=(5.0, 40.0),
                   kinds=("straight", "turn", "heading_change", "zigzag", "figure_eight",
                          "lawnmower", "dive", "climb", "speed_change"),
                   segment_s=(30.0, 120.0)) -> dict:
    """A mission of random maneuvers filling duration_s [s]; the seed fully determines it."""
    rng = np.random.default_rng(seed)
    speed = float(rng.uniform(*speed_range))
    depth = float(rng.uniform(*depth_range))
    start = {"speed_mps": round(speed, 3), "depth_m": round(depth, 2),
             "heading_deg": round(float(rng.uniform(-180, 180)), 1)}
    segs, t = [], 0.0
    while t < duration_s - 1e-9:
        dur = float(min(rng.uniform(*segment_s), duration_s - t))
        kind = str(rng.choice(kinds))
        seg = {"type": kind, "duration_s": round(dur, 3)}
        if kind == "turn":
            seg["rudder_deg"] = round(float(rng.choice([-1, 1]) * rng.uniform(3, 15)), 2)
        elif kind == "heading_change":
            seg["delta_deg"] = round(float(rng.choice([-1, 1]) * rng.uniform(20, 150)), 1)
        elif kind == "zigzag":
            a = float(rng.choice([10.0, 20.0]))
            seg["rudder_deg"], seg["switch_deg"] = a * 0.75 if a > 15 else a, a
        elif kind == "figure_eight":
            seg["rudder_deg"] = round(float(rng.uniform(8, 15)), 2)
        elif kind == "lawnmower":
            seg["leg_s"] = round(float(rng.uniform(20, 60)), 1)
        elif kind in ("dive", "climb"):
            lo, hi = depth_range
            if kind == "dive" and depth < hi - 1:
                depth = float(rng.uniform(depth + 1, hi))
            elif kind == "climb" and depth > lo + 1:
                depth = float(rng.uniform(lo, depth - 1))
            else:
                kind = seg["type"] = "straight"
            seg["depth_m"] = round(depth, 2)
        elif kind == "speed_change":
            speed = float(rng.uniform(*speed_range))
            seg["speed_mps"] = round(speed, 3)
        segs.append(seg)
        t += dur
    return validate_mission({"name": f"random-{seed}", "start": start, "segments": segs})


class MissionGuidance:
    """Turns one vehicle's mission into autopilot targets as time goes on."""

    def __init__(self, mission: dict):
        self.mission = validate_mission(mission)
        self.segments = self.mission["segments"]
        self.starts = np.concatenate([[0.0], np.cumsum([s["duration_s"] for s in self.segments])])
        self.index = -1
        self.heading = math.radians(self.mission["start"]["heading_deg"])
        self._yaw_prev = None
        self._yaw_acc = 0.0

    @property
    def duration_s(self) -> float:
        return float(self.starts[-1])

    def targets(self, t: float, yaw: float):
        """(speed [m/s], heading [rad], depth [m], rudder override [rad] or NaN) at time t [s]."""
        if self._yaw_prev is not None:
            self._yaw_acc += frames.wrap_angle(yaw - self._yaw_prev)
        self._yaw_prev = yaw
        k = int(np.searchsorted(self.starts, t, side="right") - 1)
        k = min(max(k, 0), len(self.segments) - 1)
        if k != self.index:
            self._enter(k, yaw)
        s = self.segments[k]
        ts = t - self.starts[k]
        rudder = math.nan
        kind = s["type"]
        heading = self.heading
        if kind == "turn":
            rudder = math.radians(s["rudder_deg"])
        elif kind == "heading_change":
            heading = self.seg_heading0 + math.radians(s["delta_deg"])
        elif kind == "zigzag":
            dev = math.degrees(self._yaw_acc - self.seg_yaw0)
            if self.zig_sign > 0 and dev >= s["switch_deg"]:
                self.zig_sign = -1
            elif self.zig_sign < 0 and dev <= -s["switch_deg"]:
                self.zig_sign = 1
            rudder = self.zig_sign * math.radians(s["rudder_deg"])
        elif kind == "figure_eight":
            dev = math.degrees(self._yaw_acc - self.seg_yaw0)
            if self.zig_sign > 0 and dev >= 360.0:
                self.zig_sign = -1
            elif self.zig_sign < 0 and dev <= 0.0:
                self.zig_sign = 1
            rudder = self.zig_sign * math.radians(s["rudder_deg"])
        elif kind == "lawnmower":
            # straight legs of leg_s alternate between h0 and h0 + 180°; each leg after the
            # first starts with a U-turn whose heading reference ramps at turn_rate, to
            # starboard on odd legs and back to port on even ones
            rate = math.radians(s["turn_rate_degps"])
            turn_s = math.pi / rate
            if ts < s["leg_s"]:
                leg, t_leg = 0, 0.0
            else:
                leg = 1 + int((ts - s["leg_s"]) // (s["leg_s"] + turn_s))
                t_leg = (ts - s["leg_s"]) % (s["leg_s"] + turn_s)
            ramp = min(math.pi, rate * t_leg)
            h0 = self.seg_heading0
            if leg == 0:
                heading = h0
            elif leg % 2:
                heading = h0 + ramp
            else:
                heading = h0 + math.pi - ramp
        if kind == "straight" and s["heading_deg"] is not None:
            heading = math.radians(s["heading_deg"])
        if not math.isnan(rudder):
            self.heading = yaw  # after an open-loop segment, hold the heading reached
        else:
            self.heading = heading
        return s["speed_mps"], heading, s["depth_m"], rudder

    def _enter(self, k: int, yaw: float):
        self.index = k
        self.seg_heading0 = self.heading
        self.seg_yaw0 = self._yaw_acc
        self.zig_sign = 1


class MissionController:
    """Controller for simulate.run: per-vehicle guidance, vectorised autopilot.

    missions: one mission dict per vehicle of the world; control period dt_s [s]
    (must match run()'s control_every * world.dt).
    """

    def __init__(self, world: World, missions: list[dict], dt_s: float, autopilot: Autopilot | None = None):
        if len(missions) != world.n:
            raise MissionError(f"need one mission per vehicle ({world.n}), got {len(missions)}")
        self.guidance = [MissionGuidance(m) for m in missions]
        self.autopilot = autopilot or Autopilot(world.vehicle, world.n, dt_s)
        self.targets = np.zeros((world.n, 4))

    @staticmethod
    def initial_state(world: World, missions: list[dict], autopilot: Autopilot | None = None,
                      origin_ne_m=None):
        """Put each vehicle at its mission start: depth, heading, speed, trimmed propeller,
        at horizontal NED positions origin_ne_m [N, 2] (default: the origin)."""
        ms = [validate_mission(m)["start"] for m in missions]
        depth = np.array([m["depth_m"] for m in ms])
        yaw = np.deg2rad([m["heading_deg"] for m in ms])
        speed = np.array([m["speed_mps"] for m in ms])
        ap = autopilot or Autopilot(world.vehicle, world.n, 0.1)
        pos = np.zeros((world.n, 3))
        if origin_ne_m is not None:
            pos[:, :2] = origin_ne_m
        pos[:, 2] = depth
        q = frames.euler_to_quat(np.zeros_like(yaw), np.zeros_like(yaw), yaw)
        act = np.zeros((world.n, 3))
        act[:, 2] = ap.feedforward_rpm(speed)
        v_b = np.zeros((world.n, 3))
        v_b[:, 0] = speed
        world.set_state(pos_ned=pos, q_nb=q, v_b=v_b, act=act)

    def __call__(self, t: float, world: World):
        pos, _q, C, v_b, w_b = world.kinematics()
        eul = frames.rotmat_to_euler(C)
        for i, g in enumerate(self.guidance):
            self.targets[i] = g.targets(t, eul[i, 2])
        sp, hd, dp, rud = self.targets.T
        world.set_controls(*self.autopilot.update(eul, v_b, w_b, pos[:, 2], sp, hd, dp, rudder_override=rud))
