"""The current-and-sideslip model (auvsim/estimation/current_model.py) against a vehicle whose
body velocity is built from the model's own terms in closed form: a heading swinging about NED down
at constant roll and pitch in a steady current, with a sideslip in proportion to the yaw rate."""

from __future__ import annotations

import numpy as np
import pytest

from auvsim import frames
from auvsim.estimation.current_model import CurrentSideslip, fit_current_sideslip
from auvsim.estimation.interface import load_estimator
from auvsim.navigation.rollout import ImuContext, rollout_errors, rollout_starts, start_contexts

CURRENT = np.array([0.15, -0.2, 0.0])  # NED [m/s]
V_WATER = np.array([1.5, 0.03, 0.01])  # body FRD [m/s]
K_SLIP = -2.0  # sway [m/s] per body yaw rate [rad/s]
ROLL, PITCH = 0.03, -0.05  # [rad]
DT_DVL = 0.8  # ping interval [s] (not 1 s, so that a change is not mistaken for a rate)


def _swing(t, r0=0.02, amp=0.06, period=40.0):
    """Heading ψ(t) [rad] and its rate [rad/s]: r0 t plus a sinusoid (a zigzag about a slow turn)."""
    w = 2 * np.pi / period
    return r0 * t + amp / w * (1 - np.cos(w * t)), r0 + amp * np.sin(w * t)


def _vehicle(t, turning=True):
    """C_nb [K, 3, 3], body rate ω_b [K, 3] and body velocity v_b [K, 3] at times t [K]."""
    psi, psi_dot = _swing(t) if turning else (np.zeros_like(t), np.zeros_like(t))
    C = frames.euler_to_rotmat(np.full_like(t, ROLL), np.full_like(t, PITCH), psi)
    down = np.array([0.0, 0.0, 1.0])
    w_b = np.einsum("kji,j->ki", C, down) * psi_dot[:, None]  # a rotation about NED down, in body axes
    c_b = np.einsum("kji,j->ki", C, CURRENT)
    v = V_WATER + c_b
    v[:, 1] += K_SLIP * w_b[:, 2]
    return C, w_b, v


def _recording(duration=200.0, turning=True):
    t_imu = np.arange(0.0, duration + 1e-9, 0.01)
    psi = _swing(t_imu)[0] if turning else np.zeros_like(t_imu)
    C, w_b, v = _vehicle(t_imu, turning)
    t_dvl = np.arange(0.0, duration + 1e-9, DT_DVL)
    k = np.round(t_dvl / 0.01).astype(int)
    q = frames.euler_to_quat(ROLL, PITCH, psi)
    return t_imu, C, w_b, v, t_dvl, k, q


def test_the_fit_recovers_the_current_the_water_velocity_and_the_sideslip():
    t_imu, C, w_b, v, t_dvl, k, _ = _recording()
    now = 120
    sel = slice(now - 59, now + 1)
    imu = slice(int(k[now - 59]), int(k[now]) + 1)
    v_w, c, slip = fit_current_sideslip(v[k[sel]], t_dvl[sel], np.ones(60, bool), t_imu[imu], w_b[imu], C[k[now]])
    # the ridge priors bias noise-free data by (0.02 / 0.3)² against sums over 60 pings: ≤ 1e-3 m/s
    np.testing.assert_allclose(c, CURRENT, atol=1e-3)
    np.testing.assert_allclose(v_w, V_WATER, atol=1e-3)
    assert slip == pytest.approx(K_SLIP, abs=2e-2)


def test_its_estimate_is_the_body_velocitys_mean_acceleration_over_the_last_ping_interval():
    t_imu, C, w_b, v, t_dvl, k, q = _recording()
    est, ctx = CurrentSideslip(60), ImuContext(t_imu, np.zeros_like(w_b), w_b, t_imu, q)
    worst, largest = 0.0, 0.0
    for now in range(60, 240, 7):  # the window ends one ping before the one being bridged
        X, T = v[k[now - 60 : now]][None], t_dvl[now - 60 : now][None]
        a, ok = est.predict(X, T, np.ones((1, 60), bool), context=ctx(T[0, 0], t_dvl[now]))
        assert ok[0]
        mean_accel = (v[k[now]] - v[k[now - 1]]) / DT_DVL
        worst, largest = max(worst, float(np.abs(a[0] - mean_accel).max())), max(largest, np.abs(mean_accel).max())
    # the yaw rate's 0.1 s trailing mean against its instantaneous value, and the ridge priors' bias:
    # ≤ 3e-4 m/s² against mean accelerations up to 1.3e-2 m/s²
    assert worst < 3e-4, worst
    assert largest > 1e-2


def test_the_filters_gyro_bias_estimate_comes_off_the_rates():
    """A consumer MEMS turn-on bias (1000 deg/h, about 4.8e-3 rad/s) in the samples: with the
    filter's estimate of it in the context the estimate is the unbiased one; without, the bias turns
    the current by 0.23 rad over the 60 pings' 48 s and as much again over the 48 s bridged, and the
    velocity change the model gives over those 48 s is centimetres off."""
    t_imu, C, w_b, v, t_dvl, k, q = _recording()
    bias = np.array([1.0e-3, -2.0e-3, 4.8e-3])  # body FRD [rad/s]
    est, now, ahead = CurrentSideslip(60), 120, 60  # bridged to the ping 60 intervals (48 s) on
    X, T = v[k[now - 60 : now]][None], t_dvl[now - 60 : now][None]

    def change(rates, bias_estimate):  # the model's velocity change from the window's newest ping [m/s]
        ctx = ImuContext(t_imu, np.zeros_like(rates), rates, t_imu, q)(T[0, 0], t_dvl[now - 1 + ahead])
        ctx["gyro_bias_radps"] = bias_estimate
        return est.predict(X, T, np.ones((1, 60), bool), context=ctx)[0][0] * ahead * DT_DVL

    truth = v[k[now - 1 + ahead]] - v[k[now - 1]]
    np.testing.assert_allclose(change(w_b + bias, bias), change(w_b, np.zeros(3)), atol=1e-9)
    assert np.abs(change(w_b, np.zeros(3)) - truth).max() < 5e-3
    assert np.abs(change(w_b + bias, np.zeros(3)) - truth).max() > 0.02


def test_a_bridge_of_its_estimates_follows_the_turn_where_holding_the_velocity_does_not():
    """rollout_errors with the context (the grid's rollout σ): 60 s bridged from its own output."""
    t_imu, C, w_b, v, t_dvl, k, q = _recording()
    runs = [(t_dvl, v[k], v[k], ImuContext(t_imu, np.zeros_like(w_b), w_b, t_imu, q))]
    X, T, V, TT, run = rollout_starts(runs, 60, 60.0, every_s=20.0, origin=True)
    est = CurrentSideslip(60)
    err = rollout_errors(est.predict, X, T, V, TT, start_contexts(runs, run))
    held = V - V[:, 1:2]
    assert np.sqrt(np.mean(held**2)) > 0.1  # holding the velocity is off by a tenth of a m/s
    # each estimate is the mean acceleration over its ping interval, Δv_j / Δt, to 3e-4 m/s² (above);
    # the bridge's trapezoid sums ½ (a_{j−1} + a_j), which telescopes to the true change plus
    # ½ (Δv_1 − Δv_i): a bound that does not grow with the outage
    dv = np.abs(np.diff(V, axis=1))  # Δv_j [M, h − 1, 3], dv[:, j − 1] = |V_j − V_{j−1}|
    i = np.arange(2, V.shape[1])
    bound = 0.5 * (dv[:, :1] + dv[:, i - 1]) + 3e-4 * DT_DVL * i[None, :, None]
    assert np.all(np.abs(err[:, 2:]) <= bound), np.abs(err[:, 2:] / bound).max()
    assert np.abs(err).max() < 0.2 * np.abs(held).max()


def test_a_straight_run_gives_the_held_velocity():
    t_imu, C, w_b, v, t_dvl, k, q = _recording(turning=False)
    noisy = v[k] + np.random.default_rng(0).normal(0, 0.02, (len(k), 3))
    ctx = ImuContext(t_imu, np.zeros_like(w_b), w_b, t_imu, q)
    a, ok = CurrentSideslip(60).predict(
        noisy[None, 40:100], t_dvl[None, 40:100], np.ones((1, 60), bool), ctx(t_dvl[40], t_dvl[100])
    )
    assert ok[0] and np.abs(a).max() < 1e-12  # no rotation: the current's term has nothing to turn


def test_without_a_context_it_answers_zero_and_says_it_needs_one():
    est = load_estimator("current:30")
    assert (est.window, est.name, est.needs_context) == (30, "current30", True)
    a, ok = est.predict(np.ones((5, 30, 3)), np.tile(np.arange(30.0), (5, 1)), np.ones((5, 30), bool))
    assert ok.all() and not a.any()
    with pytest.raises(ValueError, match="at least 10 pings"):
        load_estimator("current:5")
    for spec in ("current:abc", "ls:2.5"):
        with pytest.raises(ValueError, match="whole number of pings"):
            load_estimator(spec)


def test_too_few_valid_pings_abstain():
    t_imu, C, w_b, v, t_dvl, k, q = _recording()
    valid = np.zeros((1, 60), bool)
    valid[0, :9] = True
    ctx = ImuContext(t_imu, np.zeros_like(w_b), w_b, t_imu, q)
    a, ok = CurrentSideslip(60).predict(v[k[40:100]][None], t_dvl[None, 40:100], valid, ctx(t_dvl[40], t_dvl[100]))
    assert not ok[0] and np.isnan(a).all()
