"""Maneuver library: missions as data, validation errors, seeded random missions, behaviour."""

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from auvsim import tomlio
from auvsim.dynamics.simulate import run
from auvsim.dynamics.world import World
from auvsim.guidance.fleet import MissionController
from auvsim.guidance.maneuvers import (
    MANEUVERS,
    MissionError,
    maneuver,
    mission_duration,
    random_kinds,
    random_mission,
    validate_mission,
)

ROOT = Path(__file__).resolve().parents[2]


def one(kind, duration=200.0, **fields):
    return {
        "start": {"speed_mps": 1.5, "depth_m": 10, "heading_deg": 0},
        "segments": [{"type": kind, "duration_s": duration, **fields}],
    }


@pytest.fixture(scope="module")
def library_run():
    missions = [
        one("straight"),
        one("turn", rudder_deg=10),
        one("heading_change", delta_deg=90),
        one("zigzag", rudder_deg=10, switch_deg=10),
        one("figure_eight", rudder_deg=15),
        one("lawnmower", leg_s=40),
        one("dive", depth_m=30),
        one("speed_change", speed_mps=2.2),
        {"start": {"speed_mps": 1.5, "depth_m": 30}, "segments": [{"type": "climb", "depth_m": 12, "duration_s": 200}]},
        one("arc", rate_degps=-1.0),
    ]
    w = World("remus100_fossen", n=len(missions))
    MissionController.initial_state(w, missions)
    truth = run(w, 200.0, MissionController(w, missions, 0.1), control_every=10, record_every=10)
    return truth


def test_every_maneuver_type_is_exercised(library_run):
    kinds = {
        "straight",
        "turn",
        "heading_change",
        "zigzag",
        "figure_eight",
        "lawnmower",
        "dive",
        "climb",
        "speed_change",
        "arc",
    }
    assert kinds | {"waypoints"} == set(MANEUVERS)  # waypoints: test_waypoints_are_followed
    assert set(random_kinds()) == kinds  # waypoints need a place: never drawn at random
    # arcs came later: drawn only where a mission names them, so default missions stay as they were
    assert set(random_kinds(default_only=True)) == kinds - {"arc"}


@pytest.mark.parametrize("vehicle", ["remus100_fossen", "snapir_a18d"])
def test_waypoints_are_followed(vehicle):
    """Line-of-sight guidance through two points given relative to a start away from the origin: the
    vehicle passes the corner, stays near the first leg, then settles on the second (north = 100 m)."""
    m = {
        "start": {"speed_mps": 1.5, "depth_m": 10, "heading_deg": 0},
        "segments": [{"type": "waypoints", "points": [[100, 60], [100, 200]], "duration_s": 200}],
    }
    w = World(vehicle, n=1)
    MissionController.initial_state(w, [m], origin_ne_m=np.array([[500.0, -300.0]]))
    tr = run(w, 200.0, MissionController(w, [m], 0.1), control_every=10, record_every=10)
    p = tr.pos_ned_m[:, 0, :2] - [500.0, -300.0]
    d1 = np.hypot(*(p - [100.0, 60.0]).T)
    assert d1.min() < 5.0  # within the acceptance radius
    u = np.array([100.0, 60.0]) / np.hypot(100.0, 60.0)
    cross = -p[:, 0] * u[1] + p[:, 1] * u[0]
    first = tr.time_s < tr.time_s[d1.argmin()] - 5
    assert np.abs(cross[first]).max() < 5.0  # on the first leg (the heading starts 31° off it)
    settled = tr.time_s > tr.time_s[d1.argmin()] + 40
    assert np.abs(p[settled, 0] - 100.0).max() < 1.0  # on the second leg
    assert abs(np.rad2deg(tr.euler_rad[-1, 0, 2]) - 90.0) < 3.0


def test_a_new_maneuver_type_is_one_registration():
    """A user's maneuver: registered once, then validated, flown and refused like the shipped ones."""

    @maneuver("test_weave", {"amplitude_deg": (20.0, "deg"), "period_s": (None, "s")})
    def weave(g, s, ts, yaw, pos):
        return g.seg_heading0 + np.radians(s["amplitude_deg"]) * np.sin(2 * np.pi * ts / s["period_s"]), np.nan

    try:
        m = {
            "start": {"speed_mps": 1.5, "depth_m": 10, "heading_deg": 0},
            "segments": [{"type": "test_weave", "period_s": 60, "duration_s": 120}],
        }
        assert validate_mission(m)["segments"][0]["amplitude_deg"] == 20.0
        w = World("remus100_fossen", n=1)
        MissionController.initial_state(w, [m])
        tr = run(w, 120.0, MissionController(w, [m], 0.1), control_every=10, record_every=10)
        yaw = np.rad2deg(tr.euler_rad[:, 0, 2])
        assert yaw.max() > 10 and yaw.min() < -10  # it weaves both ways
        with pytest.raises(MissionError, match="missing field 'period_s'"):
            validate_mission({"segments": [{"type": "test_weave", "duration_s": 10}]})
        with pytest.raises(ValueError, match="already registered"):
            maneuver("test_weave")(weave)
    finally:
        MANEUVERS.pop("test_weave")


def test_maneuver_behaviour(library_run):
    tr = library_run
    yaw = np.rad2deg(np.unwrap(tr.euler_rad, axis=0)[:, :, 2])
    z = tr.pos_ned_m[:, :, 2]
    u = tr.v_b_mps[:, :, 0]
    assert np.abs(yaw[:, 0]).max() < 0.5  # straight holds heading
    assert yaw[-1, 1] > 360  # constant rudder keeps turning
    assert yaw[-1, 2] == pytest.approx(90, abs=1.5)  # heading change
    zz = yaw[:, 3]
    assert zz.max() > 10 and zz.min() < -10 and np.abs(zz).max() < 20  # 10/10 zigzag
    assert np.sum(np.diff(np.sign(zz[10:])) != 0) >= 4  # several swings
    f8 = yaw[:, 4]
    assert f8.max() > 355 and f8[-1] < f8.max() - 90  # a full circle, then back the other way
    lm = np.mod(yaw[:, 5] + 90, 360) - 90
    assert np.any(np.abs(lm - 180) < 3) and abs(lm[0]) < 1  # legs at 0° and 180°
    assert z[-1, 6] == pytest.approx(30, abs=0.5)  # dive
    assert z[-1, 8] == pytest.approx(12, abs=0.5)  # climb
    assert u[-1, 7] == pytest.approx(2.2, abs=0.03)  # speed change
    # arc: the heading reference turns at −1 deg/s; once the autopilot has caught up, the vehicle
    # turns at that rate (central differences of the recorded yaw, 1 s apart) and lags by a constant
    t = tr.time_s
    rate = np.gradient(yaw[:, 9], t)
    late = t > 100
    assert rate[late] == pytest.approx(-1.0, abs=0.015)  # the heading integral converges slowly
    lag = yaw[late, 9] - (-1.0 * t[late])
    assert np.ptp(lag) < 1.0 and abs(lag.mean()) < 5


def test_random_missions_are_seeded():
    a, b, c = random_mission(7, 400), random_mission(7, 400), random_mission(8, 400)
    assert a == b and a != c
    assert mission_duration(a) == pytest.approx(400)
    kinds = {s["type"] for seed in range(20) for s in random_mission(seed, 600)["segments"]}
    assert kinds == set(random_kinds(default_only=True))
    arcs = [s for seed in range(5) for s in random_mission(seed, 600, kinds=("arc",))["segments"]]
    rates = np.abs([s["rate_degps"] for s in arcs])
    assert rates.min() >= 0.5 and rates.max() <= 1.3 and {np.sign(s["rate_degps"]) for s in arcs} == {-1, 1}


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
    m = validate_mission(tomlio.loads(text))
    assert m["segments"][1]["speed_mps"] == 1.8 and m["segments"][0]["turn_rate_degps"] == 4.0
    assert validate_mission(m) == m  # normalised missions validate to themselves


@pytest.mark.parametrize(
    "mission,message",
    [
        ({"segments": [{"type": "spiral", "duration_s": 5}]}, "segments[0].type: unknown maneuver 'spiral'"),
        ({"segments": [{"type": "turn", "duration_s": 5}]}, "missing field 'rudder_deg'"),
        (
            {"segments": [{"type": "turn", "rudder_deg": 5, "duration_s": 5, "colour": 1}]},
            "unknown field(s) ['colour']",
        ),
        ({"segments": [{"type": "straight", "duration_s": -5}]}, "segments[0].duration_s: -5 is outside"),
        ({"segments": [{"type": "straight", "duration_s": "long"}]}, "expected a finite number"),
        (
            {"start": {"depth_m": 20}, "segments": [{"type": "dive", "depth_m": 10, "duration_s": 5}]},
            "a dive must go deeper",
        ),
        ({"segments": []}, "non-empty list"),
        ({"segments": [{"type": "straight", "duration_s": 5}], "extra": 1}, "unknown key(s) ['extra']"),
    ],
)
def test_bad_missions_name_the_field(mission, message):
    with pytest.raises(MissionError) as exc:
        validate_mission(mission)
    assert message in str(exc.value)


MISSIONS_TOML = """
[[missions]]
name = "survey"
start = {speed_mps = 1.5, depth_m = 12.0, heading_deg = 0.0}
segments = [{type = "waypoints", points = [[80.0, 0.0], [80.0, 80.0]], duration_s = 90.0},
            {type = "zigzag", duration_s = 30.0}]

[[missions]]
name = "dive"
start = {speed_mps = 1.2, depth_m = 8.0}
segments = [{type = "dive", depth_m = 20.0, duration_s = 60.0}]
"""


def _generate_with_missions(tmp_path, text, *extra):
    """generate.py --preset quick --mission FILE (written from `text`) --out tmp/m.h5; the finished process."""
    (tmp_path / "m.toml").write_text(text)
    cmd = [sys.executable, str(ROOT / "generate.py"), "--preset", "quick", "--mission", str(tmp_path / "m.toml")]
    return subprocess.run(
        [*cmd, *extra, "--out", str(tmp_path / "m.h5"), "-q"], capture_output=True, text=True, cwd=ROOT
    )


def test_generate_flies_a_mission_file_in_turn(tmp_path):
    """generate.py --mission: trajectory j flies missions[j % 2]; the duration is the longest mission's;
    the waypoint mission goes where its points say, relative to its random start point."""
    r = _generate_with_missions(tmp_path, MISSIONS_TOML, "--trajectories", "3")
    out = tmp_path / "m.h5"
    assert r.returncode == 0, r.stderr
    with h5py.File(out) as f:
        names = [json.loads(f[f"trajectories/{t}"].attrs["mission"])["name"] for t in sorted(f["trajectories"])]
        assert names == ["survey", "dive", "survey"]
        g = f["trajectories/000000"]
        assert g.attrs["duration_s"] == 120.0
        pos = g["truth/pos_ned_m"][()]
        t = g["truth/time_s"][()]
        rel = pos[:, :2] - pos[0, :2]
        assert np.hypot(*(rel - [80.0, 0.0]).T).min() < 5.0  # the first waypoint is reached
        assert abs(rel[t <= 90.0][-1, 0] - 80.0) < 3.0  # and the second leg runs east along north = 80 m
        assert rel[t <= 90.0][-1, 1] > 40.0
        z = f["trajectories/000001/truth/pos_ned_m"][()][:, 2]
        assert z[0] == pytest.approx(8.0, abs=0.1) and z[-1] == pytest.approx(20.0, abs=1.0)


@pytest.mark.parametrize(
    "text,needle",
    [
        (
            "[[missions]]\nsegments = [{type = 'loop', duration_s = 5.0}]\n[[missions]]\nsegments = []\n",
            "missions[0]: segments[0].type: unknown maneuver 'loop'",
        ),
        (
            "segments = [{type = 'waypoints', points = [[1.0]], duration_s = 5.0}]\n",
            "points[0]: expected [north, east]",
        ),
        ("segments = [{type = 'dive', depth_m = 500.0, duration_s = 5.0}]\n", "would reach the seabed"),
        ("segments = [", "not valid TOML"),
    ],
)
def test_bad_mission_files_are_refused_by_name(tmp_path, text, needle):
    r = _generate_with_missions(tmp_path, text)
    out = tmp_path / "m.h5"
    assert r.returncode == 2 and "Traceback" not in r.stderr and needle in r.stderr, r.stderr
    assert not out.exists() and not out.with_name("m.h5.partial").exists()


def test_the_example_missions_fly_as_they_say(tmp_path):
    """The shipped examples (auvsim/guidance/missions), each flown by `auvsim generate --mission NAME`
    for its whole duration: the survey's waypoint leg brings the vehicle back near its start and its
    lawnmower runs at the 20 m it dived to; the figure-eights hold 15 m; the dive profile reaches
    30 m and climbs back to 8 m; the box passes within its 10 m radius of every corner, twice; the
    descent spiral turns at 3 deg/s while it reaches 40 m and climbs back to 8 m. A name that is
    neither a file nor an example is refused by name."""
    from auvsim.data.generate_cli import main as generate_main
    from auvsim.data.reader import open_dataset
    from auvsim.guidance.missions import examples

    assert examples() == ["box", "descent_spiral", "dive_profile", "figure_eight", "survey"]
    tracks = {}
    for name in examples():
        out = tmp_path / f"{name}.h5"
        assert generate_main(["--mission", name, "--trajectories", "1", "--out", str(out), "-q"]) == 0
        with open_dataset(out) as ds:
            tr = ds.load(ds.trajectories()[0], groups=("truth",))["truth"]
        tracks[name] = (tr["time_s"], tr["pos_ned_m"])
    t, p = tracks["survey"]
    assert np.hypot(*p[-1, :2]) < 30.0 and np.hypot(*p[:, :2].T).max() > 200.0
    assert np.all(np.abs(p[(t > 150) & (t < 500), 2] - 20.0) < 1.5)
    t, p = tracks["figure_eight"]
    assert np.all(np.abs(p[t > 30, 2] - 15.0) < 1.0)
    t, p = tracks["dive_profile"]
    assert abs(p[np.searchsorted(t, 200.0), 2] - 30.0) < 1.0 and abs(p[-1, 2] - 8.0) < 1.0
    t, p = tracks["box"]
    corners = np.array([[300.0, 0.0], [300.0, 200.0], [100.0, 200.0], [100.0, 0.0]])
    for lap in (t < 540, t >= 540):  # each lap of the square passes every corner
        d = np.hypot(p[lap, None, 0] - corners[:, 0], p[lap, None, 1] - corners[:, 1]).min(axis=0)
        assert np.all(d < 10.0), d
    t, p = tracks["descent_spiral"]
    assert abs(p[np.searchsorted(t, 265.0), 2] - 40.0) < 2.0 and abs(p[-1, 2] - 8.0) < 1.5
    assert generate_main(["--mission", "loop_the_loop", "--out", str(tmp_path / "x.h5"), "-q"]) == 2
