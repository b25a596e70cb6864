"""Maneuver library: missions as data, validation errors, seeded random missions, behaviour."""
try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import numpy as np
import pytest

from auvsim.dynamics.simulate import run
from auvsim.dynamics.world import World
from auvsim.guidance.maneuvers import (
    MANEUVERS,
    MissionController,
    MissionError,
    mission_duration,
    random_mission,
    validate_mission,
)


def one(kind, duration=200.0, **fields):
    return {"start": {"speed_mps": 1.5, "depth_m": 10, "heading_deg": 0},
            "segments": [{"type": kind, "duration_s": duration, **fields}]}


@pytest.fixture(scope="module")
def library_run():
    missions = [one("straight"), one("turn", rudder_deg=10), one("heading_change", delta_deg=90),
                one("zigzag", rudder_deg=10, switch_deg=10), one("figure_eight", rudder_deg=15),
                one("lawnmower", leg_s=40), one("dive", depth_m=30), one("speed_change", speed_mps=2.2),
                {"start": {"speed_mps": 1.5, "depth_m": 30}, "segments": [{"type": "climb", "depth_m": 12, "duration_s": 200}]}]
    w = World("remus100_fossen", n=len(missions))
    MissionController.initial_state(w, missions)
    truth = run(w, 200.0, MissionController(w, missions, 0.1), control_every=10, record_every=10)
    return truth


def test_every_maneuver_type_is_exercised(library_run):
    kinds = {"straight", "turn", "heading_change", "zigzag", "figure_eight", "lawnmower", "dive", "climb", "speed_change"}
    assert kinds == set(MANEUVERS)


def test_maneuver_behaviour(library_run):
    tr = library_run
    yaw = np.rad2deg(np.unwrap(tr.euler_rad, axis=0)[:, :, 2])
    z = tr.pos_ned_m[:, :, 2]
    u = tr.v_b_mps[:, :, 0]
    assert np.abs(yaw[:, 0]).max() < 0.5                        # straight holds heading
    assert yaw[-1, 1] > 360                                     # constant rudder keeps turning
    assert yaw[-1, 2] == pytest.approx(90, abs=1.5)             # heading change
    zz = yaw[:, 3]
    assert zz.max() > 10 and zz.min() < -10 and np.abs(zz).max() < 20  # 10/10 zigzag
    assert np.sum(np.diff(np.sign(zz[10:])) != 0) >= 4           # several swings
    f8 = yaw[:, 4]
    assert f8.max() > 355 and f8[-1] < f8.max() - 90             # a full circle, then back the other way
    lm = np.mod(yaw[:, 5] + 90, 360) - 90
    assert np.any(np.abs(lm - 180) < 3) and abs(lm[0]) < 1         # legs at 0° and 180°
    assert z[-1, 6] == pytest.approx(30, abs=0.5)                # dive
    assert z[-1, 8] == pytest.approx(12, abs=0.5)                # climb
    assert u[-1, 7] == pytest.approx(2.2, abs=0.03)              # speed change


def test_random_missions_are_seeded():
    a, b, c = random_mission(7, 400), random_mission(7, 400), random_mission(8, 400)
    assert a == b and a != c
    assert mission_duration(a) == pytest.approx(400)
    kinds = {s["type"] for seed in range(20) for s in random_mission(seed, 600)["segments"]}
    assert kinds == set(MANEUVERS)


def test_mission_from_toml():
    text = """
    name = "survey"
    [start]
    speed_mps = 1.8
    depth_m = 15
    [[segments]]
    type = "lawnmower"
    leg_s = 60
    duration_s = 400
    [[segments]]
    type = "zigzag"
    rudder_deg = 20
    switch_deg = 20
    duration_s = 100
    """
    m = validate_mission(tomllib.loads(text))
    assert m["segments"][1]["speed_mps"] == 1.8 and m["segments"][0]["turn_rate_degps"] == 4.0
    assert validate_mission(m) == m  # normalised missions validate to themselves


@pytest.mark.parametrize("mission,message", [
    ({"segments": [{"type": "spiral", "duration_s": 5}]}, "segments[0].type: unknown maneuver 'spiral'"),
    ({"segments": [{"type": "turn", "duration_s": 5}]}, "missing field 'rudder_deg'"),
    ({"segments": [{"type": "turn", "rudder_deg": 5, "duration_s": 5, "colour": 1}]}, "unknown field(s) ['colour']"),
    ({"segments": [{"type": "straight", "duration_s": -5}]}, "segments[0].duration_s: -5 is outside"),
    ({"segments": [{"type": "straight", "duration_s": "long"}]}, "expected a finite number"),
    ({"start": {"depth_m": 20}, "segments": [{"type": "dive", "depth_m": 10, "duration_s": 5}]}, "a dive must go deeper"),
    ({"segments": []}, "non-empty list"),
    ({"segments": [{"type": "straight", "duration_s": 5}], "extra": 1}, "unknown key(s) ['extra']"),
])
def test_bad_missions_name_the_field(mission, message):
    with pytest.raises(MissionError) as exc:
        validate_mission(mission)
    assert message in str(exc.value)
