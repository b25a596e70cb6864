"""FleetGuidance (all vehicles at once) gives MissionGuidance's targets (one vehicle at a time) bit for bit."""

import math

import numpy as np
import pytest

from auvsim.guidance import fleet
from auvsim.guidance.fleet import FleetGuidance
from auvsim.guidance.maneuvers import MANEUVERS, MissionGuidance, maneuver, random_kinds, random_mission


def _missions():
    kinds = tuple(random_kinds())  # every kind a random mission draws, arcs included
    ms = [random_mission(seed, 300.0, kinds=kinds, segment_s=(10.0, 40.0)) for seed in range(12)]
    ms.append(  # several legs and U-turns, a whole figure eight
        {
            "start": {"speed_mps": 1.5, "depth_m": 10, "heading_deg": -170},
            "segments": [
                {"type": "lawnmower", "leg_s": 8, "turn_rate_degps": 20, "duration_s": 150},
                {"type": "figure_eight", "rudder_deg": 12, "duration_s": 150},
            ],
        }
    )
    ms.append(
        {
            "start": {"speed_mps": 1.5, "depth_m": 10, "heading_deg": 30},
            "segments": [
                {"type": "waypoints", "points": [[40, 0], [40, 40], [0, 40]], "duration_s": 120, "radius_m": 8},
                {"type": "straight", "heading_deg": -45, "duration_s": 60},
                {"type": "straight", "duration_s": 60},
                {"type": "turn", "rudder_deg": -12, "duration_s": 60},
            ],
        }
    )
    return ms


def _drive(guides, fleet, steps, seed, dt=0.1):
    """Yaw random walks with drifts (so zigzags reverse and figure eights complete) and positions
    following the yaw; the same inputs to both, every target compared."""
    rng = np.random.default_rng(seed)
    n = len(guides)
    yaw = rng.uniform(-math.pi, math.pi, n)
    drift = rng.choice([-1, 1], n) * rng.uniform(0.005, 0.06, n)
    pos = rng.uniform(-50, 50, (n, 2))
    for k in range(steps):
        t = k * dt
        want = np.array([g.targets(t, float(yaw[i]), pos[i]) for i, g in enumerate(guides)])
        got = fleet.targets(t, yaw, pos)
        np.testing.assert_array_equal(got, want, err_msg=f"step {k}, t = {t} s")
        if k % 300 == 0:
            drift = -drift
        yaw = np.remainder(yaw + drift + rng.normal(0, 0.02, n) + math.pi, 2 * math.pi) - math.pi
        pos = pos + 0.15 * np.stack([np.cos(yaw), np.sin(yaw)], axis=1)
    return want


def test_fleet_targets_are_the_per_vehicle_targets_bit_for_bit():
    ms = _missions()
    last = _drive([MissionGuidance(m) for m in ms], FleetGuidance(ms), 3000, seed=1)
    # the comparison saw what it should: segments past their end hold the last one, rudders both ways
    assert np.isfinite(last[:, 1]).all()
    assert {s["type"] for m in ms for s in m["segments"]} >= set(random_kinds()) | {"waypoints"}


def test_a_kind_without_vectorised_command_is_flown_per_vehicle():
    """A user's maneuver with state of its own (set on `g`) runs through the per-vehicle view."""

    @maneuver("test_pulse", {"rudder_deg": (5.0, "deg")})
    def pulse(g, s, ts, yaw, pos):
        g.count = getattr(g, "count", 0) + 1  # state of the command's own, kept per vehicle
        g.zig_sign = -g.zig_sign if g.count % 7 == 0 else g.zig_sign
        return g.seg_heading0 + 0.01 * g.count, g.zig_sign * math.radians(s["rudder_deg"])

    try:
        assert pulse not in fleet._COMPILED and MANEUVERS["zigzag"].command in fleet._COMPILED
        m = {
            "start": {"speed_mps": 1.5, "depth_m": 10, "heading_deg": 0},
            "segments": [
                {"type": "zigzag", "duration_s": 20},
                {"type": "test_pulse", "duration_s": 20},
                {"type": "arc", "rate_degps": 1.0, "duration_s": 20},
            ],
        }
        other = random_mission(5, 60.0)
        _drive([MissionGuidance(x) for x in (m, other, m)], FleetGuidance([m, other, m]), 600, seed=2)
    finally:
        MANEUVERS.pop("test_pulse")


def test_a_replaced_shipped_command_is_flown_per_vehicle(monkeypatch):
    """A shipped kind whose command was replaced is not the compiled loop's any more."""
    zig = MANEUVERS["zigzag"]

    def wide(g, s, ts, yaw, pos):
        h, r = zig.command(g, s, ts, yaw, pos)
        return h, 2 * r

    monkeypatch.setitem(MANEUVERS, "zigzag", zig.__class__(**{**zig.__dict__, "command": wide}))
    m = {
        "start": {"speed_mps": 1.5, "depth_m": 10, "heading_deg": 0},
        "segments": [{"type": "zigzag", "duration_s": 60}],
    }
    last = _drive([MissionGuidance(m)], FleetGuidance([m]), 300, seed=4)
    assert abs(last[0, 3]) == pytest.approx(math.radians(20))


@pytest.mark.parametrize(
    "segment",
    [
        {"type": "zigzag"},
        {"type": "figure_eight"},
        {"type": "lawnmower", "leg_s": 5.0},
        {"type": "arc", "rate_degps": 2.0},
        {"type": "heading_change", "delta_deg": 30},
        {"type": "straight", "heading_deg": 20},
        {"type": "turn", "rudder_deg": 5},
    ],
)
def test_the_comparison_sees_one_bit(segment, monkeypatch):
    """The comparison can fail: the compiled loop's heading or rudder one bit off, for each kind."""
    commands = fleet._commands

    def off_by_a_bit(*args):
        commands(*args)
        out_heading, out_rudder = args[-2:]
        out_heading[:] = np.nextafter(out_heading, np.inf)
        out_rudder[:] = np.nextafter(out_rudder, np.inf)

    monkeypatch.setattr(fleet, "_commands", off_by_a_bit)
    m = {"start": {"speed_mps": 1.5, "depth_m": 10, "heading_deg": 10}, "segments": [{**segment, "duration_s": 60}]}
    with pytest.raises(AssertionError):
        _drive([MissionGuidance(m)], FleetGuidance([m]), 200, seed=3)
