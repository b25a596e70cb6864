"""Autopilot step responses: settling time, overshoot, actuator limits, no wind-up."""

import numpy as np
import pytest

from auvsim import frames
from auvsim.dynamics.simulate import run
from auvsim.dynamics.world import World
from auvsim.guidance.autopilot import Autopilot
from auvsim.vehicles.loader import load_vehicle

# vehicle -> limits for (heading 30°, depth +10 m, speed +0.5 m/s): (settle 5 % [s], overshoot [%])
LIMITS = {
    "remus100_fossen": {"heading": (15, 10), "depth": (40, 10), "speed": (10, 10)},
    "snapir_a18d": {"heading": (40, 10), "depth": (60, 10), "speed": (20, 10)},
}


def step_metrics(t, y, target):
    y0 = y[0]
    step = target - y0
    overshoot = max(0.0, (np.max((y - y0) / step) - 1) * 100)
    outside = np.abs(y - target) > 0.05 * abs(step)
    settle = t[np.nonzero(outside)[0][-1] + 1] if outside.any() else 0.0
    return settle, overshoot


@pytest.fixture(scope="module", params=["remus100_fossen", "snapir_a18d"])
def responses(request):
    name = request.param
    w = World(name, n=4, dt=0.01)
    ap = Autopilot(w.vehicle, 4, 0.1)
    sp = 2.0
    w.set_state(pos_ned=[0, 0, 10], v_b=[sp, 0, 0], act=[0, 0, ap.feedforward_rpm(sp)])
    heading = np.deg2rad([30, 170, 0, 0])
    depth = np.array([10, 10, 20, 10.0])
    speed = np.array([sp, sp, sp, sp + 0.5])
    log = []

    def ctl(t, world):
        pos, _q, C, v, wb = world.kinematics()
        cmd = ap.update(frames.rotmat_to_euler(C), v, wb, pos[:, 2], speed, heading, depth)
        log.append(np.array(cmd))
        world.set_controls(*cmd)

    truth = run(w, 150.0, ctl, control_every=10, record_every=10)
    return name, w.vehicle, truth, np.array(log)


def test_heading_step(responses):
    name, _v, tr, _ = responses
    settle, over = step_metrics(tr.time_s, np.rad2deg(tr.euler_rad[:, 0, 2]), 30.0)
    lim_settle, lim_over = LIMITS[name]["heading"]
    print(f"{name} heading 30°: settle {settle:.1f} s, overshoot {over:.1f} %")
    assert settle < lim_settle and over < lim_over


def test_depth_step(responses):
    name, _v, tr, _ = responses
    settle, over = step_metrics(tr.time_s, tr.pos_ned_m[:, 2, 2], 20.0)
    lim_settle, lim_over = LIMITS[name]["depth"]
    print(f"{name} depth +10 m: settle {settle:.1f} s, overshoot {over:.1f} %")
    assert settle < lim_settle and over < lim_over


def test_speed_step(responses):
    name, _v, tr, _ = responses
    settle, over = step_metrics(tr.time_s, tr.v_b_mps[:, 3, 0], 2.5)
    lim_settle, lim_over = LIMITS[name]["speed"]
    print(f"{name} speed +0.5 m/s: settle {settle:.1f} s, overshoot {over:.1f} %")
    assert settle < lim_settle and over < lim_over


def test_no_windup_after_long_saturation(responses):
    """A 170° heading step saturates the rudder for tens of seconds; the integrator must not
    carry that into a large overshoot."""
    name, v, tr, log = responses
    rudder = log[:, 0, 1]
    saturated_s = np.sum(np.abs(rudder) >= v.fin_max_rad - 1e-12) * 0.1  # control period 0.1 s
    print(f"{name}: rudder saturated {saturated_s:.1f} s")
    assert saturated_s > 10.0
    yaw = np.rad2deg(np.unwrap(tr.euler_rad[:, 1, 2]))
    assert yaw.max() - 170.0 < 3.0
    assert abs(yaw[-1] - 170.0) < 1.0


def test_commands_respect_actuator_limits(responses):
    _name, v, _tr, log = responses
    assert np.all(np.abs(log[:, 0]) <= v.fin_max_rad + 1e-12)
    assert np.all(np.abs(log[:, 1]) <= v.fin_max_rad + 1e-12)
    assert np.all((log[:, 2] >= 0) & (log[:, 2] <= v.max_rpm))


def test_depth_holds_while_turning(responses):
    name, _v, tr, _ = responses
    assert np.abs(tr.pos_ned_m[-1, :2, 2] - 10).max() < 0.3, name


def test_compiled_update_is_bit_identical_to_numpy():
    """Autopilot.update (numba) against update_numpy over 300 control steps of random states that
    saturate every loop both ways, with overrides on some vehicles and NaN (autopilot) on others."""
    v = load_vehicle("snapir_a18d")
    a, b = Autopilot(v, 16, 0.1), Autopilot(v, 16, 0.1)
    rng = np.random.default_rng(4)
    saturated = 0
    for _ in range(300):
        eul = rng.normal(0, 0.6, (16, 3))
        vb, wb = rng.normal(1, 1, (16, 3)), rng.normal(0, 0.3, (16, 3))
        depth, sp, hd, dp = (
            rng.uniform(0, 30, 16),
            rng.uniform(0, 3, 16),
            rng.uniform(-4, 4, 16),
            rng.uniform(0, 30, 16),
        )
        ov = np.where(rng.random(16) < 0.3, rng.normal(0, 0.5, 16), np.nan)
        ra = a.update(eul, vb, wb, depth, sp, hd, dp, rudder_override=ov, stern_override=ov[::-1].copy())
        rb = b.update_numpy(eul, vb, wb, depth, sp, hd, dp, rudder_override=ov, stern_override=ov[::-1].copy())
        for x, y in zip(ra, rb):
            np.testing.assert_array_equal(x, y)
        saturated += int(np.sum(np.abs(ra[0]) == a.fin_max) + np.sum(ra[2] == 0) + np.sum(ra[2] == a.rpm_max))
        np.testing.assert_array_equal(
            np.c_[a.i_speed, a.i_heading, a.i_depth], np.c_[b.i_speed, b.i_heading, b.i_depth]
        )
    assert saturated > 100
