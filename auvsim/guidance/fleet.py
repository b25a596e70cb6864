"""Mission guidance for all vehicles of a World at once, and the mission controller that flies it.

`FleetGuidance(missions).targets(t, yaw, pos_ne)` gives, for N vehicles, what N
`maneuvers.MissionGuidance` objects give one by one, bit for bit
(tests/guidance/test_fleet.py). The maneuvers shipped in maneuvers.py run in one
compiled loop over the vehicles (`_commands`: the scalar commands' float
operations in their order, so the same bits); a maneuver registered by a user,
or a shipped one whose command was replaced, runs its scalar command per vehicle
through `_VehicleState`, a view of that vehicle's row of the fleet's state.
Headings and yaw [rad] NED, positions NED north/east [m], times [s].

`MissionController(world, missions, dt_s)` is the controller simulate.run calls
at 10 Hz: this guidance, then the vectorised autopilot.
"""

from __future__ import annotations

import bisect
import math

import numba
import numpy as np

from auvsim import frames
from auvsim.dynamics.world import World
from auvsim.guidance import maneuvers as lib
from auvsim.guidance.autopilot import Autopilot

_DEG = math.pi / 180.0  # what math.radians multiplies by
_TO_DEG = 180.0 / math.pi  # what math.degrees multiplies by

# the compiled loop's maneuvers: code -> the shipped command it reproduces, and the fields it reads
HOLD, STRAIGHT, TURN, HEADING_CHANGE, ZIGZAG, FIGURE_EIGHT, LAWNMOWER, ARC = range(8)
_COMPILED = {
    lib._hold: (HOLD, ()),
    lib._straight: (STRAIGHT, ("heading_deg",)),
    lib._turn: (TURN, ("rudder_deg",)),
    lib._heading_change: (HEADING_CHANGE, ("delta_deg",)),
    lib._zigzag: (ZIGZAG, ("rudder_deg", "switch_deg")),
    lib._figure_eight: (FIGURE_EIGHT, ("rudder_deg",)),
    lib._lawnmower: (LAWNMOWER, ("leg_s", "turn_rate_degps")),
    lib._arc: (ARC, ("rate_degps",)),
}


@numba.njit(cache=True)
def _commands(ts, code, p0, p1, heading, seg_heading0, yaw_acc, seg_yaw0, zig_sign, out_heading, out_rudder):
    """Heading [rad] and rudder override [rad] or NaN of each vehicle whose code >= 0, ts [N] into its
    segment, p0, p1 [N] the segment's fields (NaN: none); zig_sign [N] is updated (zigzag, figure eight)."""
    for i in range(code.shape[0]):
        c = code[i]
        if c < 0:
            continue
        h = heading[i]
        rudder = math.nan
        if c == STRAIGHT:
            if not math.isnan(p0[i]):
                h = p0[i] * _DEG
        elif c == TURN:
            rudder = p0[i] * _DEG
        elif c == HEADING_CHANGE:
            h = seg_heading0[i] + p0[i] * _DEG
        elif c == ZIGZAG or c == FIGURE_EIGHT:
            dev = (yaw_acc[i] - seg_yaw0[i]) * _TO_DEG  # MissionGuidance.yaw_change_deg
            high, low = (p1[i], -p1[i]) if c == ZIGZAG else (360.0, 0.0)
            if zig_sign[i] > 0 and dev >= high:
                zig_sign[i] = -1
            elif zig_sign[i] < 0 and dev <= low:
                zig_sign[i] = 1
            rudder = zig_sign[i] * (p0[i] * _DEG)
        elif c == LAWNMOWER:
            leg_s = p0[i]
            rate = p1[i] * _DEG
            turn_s = math.pi / rate
            if ts[i] < leg_s:
                leg, t_leg = 0, 0.0
            else:
                leg = 1 + int((ts[i] - leg_s) // (leg_s + turn_s))
                t_leg = (ts[i] - leg_s) % (leg_s + turn_s)
            ramp = min(math.pi, rate * t_leg)
            h0 = seg_heading0[i]
            if leg == 0:
                h = h0
            elif leg % 2:
                h = h0 + ramp
            else:
                h = h0 + math.pi - ramp
        elif c == ARC:
            h = seg_heading0[i] + (p0[i] * _DEG) * ts[i]
        out_heading[i] = h
        out_rudder[i] = rudder


class FleetGuidance:
    """MissionGuidance for N vehicles at once (see the module doc). Segment changes are found by
    comparing t with each vehicle's current segment [from, until)."""

    def __init__(self, missions: list[dict]):
        self.reference = [lib.MissionGuidance(m) for m in missions]  # parsed missions and segment starts
        n = self.n = len(missions)
        self.heading = np.array([g.heading for g in self.reference], float)
        self.yaw_prev = None
        self.yaw_acc = np.zeros(n)
        self.origin_ne = None
        self.index = np.full(n, -1)
        self._from = np.full(n, np.inf)  # the current segment's [from, until) in time [s]: none yet
        self._until = np.full(n, -np.inf)
        self._start = np.zeros(n)  # the current segment's start time [s] (MissionGuidance.starts[k])
        self.seg_heading0 = np.zeros(n)
        self.seg_yaw0 = np.zeros(n)
        self.zig_sign = np.ones(n, np.int64)
        self.leg = np.zeros(n, np.int64)
        self.leg_from = [None] * n
        self.extra = [{} for _ in range(n)]  # attributes a scalar command sets on its vehicle
        self.segment = [None] * n
        self._speed, self._depth = np.zeros(n), np.zeros(n)
        self._code = np.full(n, -1, np.int64)  # the compiled loop's maneuver, -1: the scalar command
        self._p = np.full((2, n), np.nan)  # the compiled maneuvers' fields
        self._scalar: list[int] = []
        self._out_heading, self._out_rudder = np.empty(n), np.empty(n)

    def targets(self, t: float, yaw, pos_ne=None) -> np.ndarray:
        """[N, 4]: speed [m/s], heading [rad], depth [m], rudder override [rad] or NaN, at time t [s],
        given the vehicles' yaw [N] (rad) and NED north/east positions [N, 2] (m)."""
        yaw = np.array(yaw, float)
        if self.yaw_prev is not None:
            self.yaw_acc += np.remainder(yaw - self.yaw_prev + math.pi, 2 * math.pi) - math.pi  # _wrap
        self.yaw_prev = yaw
        if pos_ne is not None and self.origin_ne is None:
            self.origin_ne = np.array(np.asarray(pos_ne)[:, :2], float)
        moved = np.flatnonzero(~((self._from <= t) & (t < self._until)))
        for i in moved:
            self._enter(int(i), t, pos_ne)
        if len(moved):
            self._scalar = [int(i) for i in np.flatnonzero(self._code < 0)]
        ts = t - self._start
        heading, rudder = self._out_heading, self._out_rudder
        _commands(ts, self._code, *self._p, self.heading, self.seg_heading0, self.yaw_acc, self.seg_yaw0,
                  self.zig_sign, heading, rudder)  # fmt: skip
        for i in self._scalar:
            s = self.segment[i]
            pos = None if pos_ne is None else np.asarray(pos_ne)[i, :2]
            command = lib.MANEUVERS[s["type"]].command
            heading[i], rudder[i] = command(_VehicleState(self, i), s, ts[i], float(yaw[i]), pos)
        self.heading = np.where(np.isnan(rudder), heading, yaw)  # after an open-loop segment, hold its heading
        return np.stack([self._speed, heading, self._depth, rudder], axis=1)

    def _enter(self, i: int, t: float, pos_ne):
        """Vehicle i's segment at time t: where it changed, enter it as MissionGuidance._enter does."""
        ref = self.reference[i]
        k = bisect.bisect_right(ref._starts, t) - 1
        k = min(max(k, 0), len(ref.segments) - 1)
        self._from[i] = -np.inf if k == 0 else ref.starts[k]
        self._until[i] = np.inf if k == len(ref.segments) - 1 else ref.starts[k + 1]
        if k == self.index[i]:
            return
        self.index[i], self._start[i] = k, ref.starts[k]
        self.seg_heading0[i], self.seg_yaw0[i] = self.heading[i], self.yaw_acc[i]
        self.zig_sign[i], self.leg[i] = 1, 0
        self.leg_from[i] = None if pos_ne is None else np.array(np.asarray(pos_ne)[i, :2], float)
        s = self.segment[i] = ref.segments[k]
        self._speed[i], self._depth[i] = s["speed_mps"], s["depth_m"]
        code, fields = _COMPILED.get(lib.MANEUVERS[s["type"]].command, (-1, ()))
        self._code[i] = code
        self._p[:, i] = math.nan
        for j, name in enumerate(fields):
            self._p[j, i] = math.nan if s[name] is None else float(s[name])


class _VehicleState:
    """Vehicle i of a FleetGuidance as a scalar command sees a MissionGuidance: its heading,
    segment start heading and yaw, zigzag sign, leg, leg start, origin and yaw_change_deg read and
    written in the fleet's arrays; other attributes it sets are kept per vehicle."""

    _ROWS = ("heading", "seg_heading0", "seg_yaw0", "zig_sign", "leg", "index")

    def __init__(self, fleet: FleetGuidance, i: int):
        object.__setattr__(self, "_fleet", fleet)
        object.__setattr__(self, "_i", i)

    @property
    def yaw_change_deg(self) -> float:
        f, i = self._fleet, self._i
        return math.degrees(f.yaw_acc[i] - f.seg_yaw0[i])

    @property
    def origin_ne(self):
        f = self._fleet
        return None if f.origin_ne is None else f.origin_ne[self._i]

    def __getattr__(self, name):
        f, i = self._fleet, self._i
        if name in self._ROWS:
            return getattr(f, name)[i].item()
        if name == "leg_from":
            return f.leg_from[i]
        if name in f.extra[i]:
            return f.extra[i][name]
        return getattr(f.reference[i], name)  # the mission, its segments and starts

    def __setattr__(self, name, value):
        f, i = self._fleet, self._i
        if name in self._ROWS:
            getattr(f, name)[i] = value
        elif name == "leg_from":
            f.leg_from[i] = value
        else:
            f.extra[i][name] = value


class MissionController:
    """Controller for simulate.run: guidance (FleetGuidance) and autopilot, vectorised over vehicles.

    missions: one mission dict per vehicle of the world; control period dt_s [s]
    (must match run()'s control_every * world.dt).
    """

    def __init__(self, world: World, missions: list[dict], dt_s: float, autopilot: Autopilot | None = None):
        if len(missions) != world.n:
            raise lib.MissionError(f"need one mission per vehicle ({world.n}), got {len(missions)}")
        self.guidance = FleetGuidance(missions)
        self.autopilot = autopilot or Autopilot(world.vehicle, world.n, dt_s)
        self.targets = np.zeros((world.n, 4))

    @staticmethod
    def initial_state(world: World, missions: list[dict], autopilot: Autopilot | None = None, origin_ne_m=None):
        """Put each vehicle at its mission start: depth, heading, speed, trimmed propeller,
        at horizontal NED positions origin_ne_m [N, 2] (default: the origin)."""
        ms = [lib.validate_mission(m)["start"] for m in missions]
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
        self.targets = self.guidance.targets(t, eul[:, 2], pos[:, :2])
        sp, hd, dp, rud = self.targets.T
        world.set_controls(*self.autopilot.update(eul, v_b, w_b, pos[:, 2], sp, hd, dp, rudder_override=rud))
