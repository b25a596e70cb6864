"""Waypoint legs against the turning circle, closed form, and the closest approach per waypoint."""

from __future__ import annotations

import json
import math

import numpy as np

from auvsim.guidance.waypoint_check import closest_approaches, leg_warnings

SQUARE = {"segments": [{"type": "waypoints", "points": [[0, 0], [100, 0], [100, 100], [0, 100]], "duration_s": 600}]}


def test_turns_and_legs_against_the_turning_circle():
    # a 90 deg turn needs R tan(45 deg) = R of leg on either side: D_t = 150 m fits 100 m legs as
    # far as the turns go, but every leg is then shorter than the circle
    assert leg_warnings(SQUARE, 30.0) == []
    w = leg_warnings(SQUARE, 150.0)
    assert sum("shorter than the vehicle's turning diameter" in x for x in w) == 3
    assert not any("turn at point" in x for x in w)
    w = leg_warnings(SQUARE, 250.0)  # R tan 45 = 125 m > 100 m
    assert sum("turn at point" in x and "needs 125 m" in x for x in w) == 2
    # a 60 deg turn (120 deg between the legs' directions): R tan(60) = 1.732 R
    zig = {"segments": [{"type": "waypoints", "points": [[0, 0], [100, 0], [50, 86.6]], "duration_s": 60}]}
    assert leg_warnings(zig, 80.0) == []  # R tan 60 = 69.3 m of 100 m legs, legs longer than 80 m
    w = leg_warnings(zig, 120.0)  # R tan 60 = 103.9 m > 100 m legs
    assert any("120 deg turn at point 1 needs 104 m" in x for x in w), w
    back = {"segments": [{"type": "waypoints", "points": [[0, 0], [100, 0], [0, 0]], "duration_s": 60}]}
    assert any("reverses the path" in x for x in leg_warnings(back, 20.0))


def test_closest_approach_is_measured_during_its_segment():
    t = np.arange(0.0, 200.0, 1.0)
    track = np.column_stack([t - 100.0, np.full_like(t, 7.0)])  # a straight pass 7 m east of the line
    mission = {
        "segments": [
            {"type": "straight", "duration_s": 100.0},
            {"type": "waypoints", "points": [[-50.0, 0.0], [50.0, 0.0]], "radius_m": 5.0, "duration_s": 100.0},
        ]
    }
    rows = closest_approaches(mission, track, t, origin_ne=[0.0, 0.0])
    # the first point was passed (7 m) at t = 50 s, before its segment started: its closest during
    # the segment is where the track is at t = 100 s, 50 m on
    assert rows[0]["closest_m"] == round(math.hypot(50.0, 7.0), 2) and not rows[0]["reached"]
    assert rows[1]["closest_m"] == 7.0 and not rows[1]["reached"]
    shifted = closest_approaches(mission, track, t, origin_ne=[0.0, 5.0])
    assert shifted[1]["closest_m"] == 2.0 and shifted[1]["reached"]


def test_generate_reports_the_waypoints_it_flew(tmp_path, capsys):
    from auvsim.data.generate_cli import main as generate_main

    tight = tmp_path / "tight.toml"
    tight.write_text(
        '[start]\nspeed_mps = 1.5\ndepth_m = 10.0\n\n[[segments]]\ntype = "waypoints"\n'
        "points = [[60.0, 0.0], [60.0, 4.0], [120.0, 4.0]]\nduration_s = 120.0\n"
    )
    assert generate_main(["--mission", str(tight), "--trajectories", "1", "--out", str(tmp_path / "t.h5")]) == 0
    out = capsys.readouterr()
    assert "shorter than the vehicle's turning diameter" in out.err  # the 4 m leg
    report = json.loads(out.out)["waypoints"]["mission"]
    assert report["trajectory"] == "000000" and [r["point"] for r in report["points"]] == [0, 1, 2]
    assert all(np.isfinite(r["closest_m"]) for r in report["points"])
