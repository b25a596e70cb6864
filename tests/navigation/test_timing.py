"""When an estimate holds (auvsim/navigation/timing.py) and the accel update that applies it there: a
known delay is found, least squares is at its window's centre, and a delayed true acceleration is
consistent in the accel update only at its own time."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from auvsim.data import generate as datagen
from auvsim.data.config import load_preset
from auvsim.data.reader import open_dataset
from auvsim.estimation.least_squares import LeastSquares
from auvsim.navigation.filter import NavigationError, run_filter
from auvsim.navigation.timing import calibrate_lag, truth_at
from auvsim.navigation.tuning import nav_config

W = 2 * np.pi / 20  # a 20 s period: turns of the size the grid's maneuvers make


def _truth(duration=200.0):
    """A truth group at 100 Hz: v_b = (1.5 + 0.3 sin ωt, 0.2 cos ωt, 0.05 sin 2ωt) and its derivative."""
    t = np.arange(0.0, duration, 0.01)
    v = np.stack([1.5 + 0.3 * np.sin(W * t), 0.2 * np.cos(W * t), 0.05 * np.sin(2 * W * t)], 1)
    a = np.stack([0.3 * W * np.cos(W * t), -0.2 * W * np.sin(W * t), 0.1 * W * np.cos(2 * W * t)], 1)
    return {"time_s": t, "v_b_mps": v, "vdot_b_mps2": a}


class _Delayed:
    """The true vdot_b at the newest sample of each window less `lag` [s]: an exact estimator late by
    a known time."""

    window = 4

    def __init__(self, truth, lag):
        self.truth, self.lag = truth, lag

    def predict(self, X, t, valid):
        return truth_at(self.truth, np.asarray(t)[:, -1] - self.lag), np.ones(len(X), bool)


def test_a_known_delay_is_found_and_least_squares_sits_at_its_windows_centre():
    tr = _truth()
    t_new = np.arange(10.0, 190.0, 1.0)
    tid = np.full(len(t_new), "a", dtype=object)
    a = truth_at(tr, t_new - 0.7)
    lag, rmse, rmse0 = calibrate_lag(a, np.ones(len(a), bool), t_new, tid, {"a": tr})
    assert lag == pytest.approx(0.7) and rmse < 1e-4 and rmse0 > 0.01
    # least squares over N pings 1 s apart: the slope of a smooth velocity at the window's centre
    for n in (3, 4, 6):
        T = t_new[:, None] + np.arange(1 - n, 1.0)[None]
        X = np.stack([np.interp(T, tr["time_s"], tr["v_b_mps"][:, k]) for k in range(3)], -1)
        a, ok = LeastSquares(n).predict(X, T, np.ones(T.shape, bool))
        lag, rmse, rmse0 = calibrate_lag(a, ok, t_new, tid, {"a": tr})
        assert lag == pytest.approx((n - 1) / 2, abs=0.051), n
        assert rmse < 0.2 * rmse0, (n, rmse, rmse0)
    with pytest.raises(ValueError, match="start at 0"):
        calibrate_lag(a, ok, t_new, tid, {"a": tr}, lags=[0.5, 1.0])


@pytest.fixture(scope="module")
def turning(tmp_path_factory):
    """One tactical-grade vehicle flying a figure-eight for 100 s (the quick preset)."""
    cfg = load_preset("quick")
    cfg["dataset"].update(trajectories=1, duration_s=100.0, batch_size=1, seed=3)
    cfg["mission"]["maneuvers"] = ["figure_eight"]
    cfg["imu"] = {"preset": "tactical"}
    path = tmp_path_factory.mktemp("timing") / "f8.h5"
    datagen.generate(cfg, path, progress=False)
    with open_dataset(path) as ds:
        return nav_config(ds.settings), ds.load("000000")


def test_a_delayed_true_acceleration_is_consistent_in_the_accel_update_only_at_its_time(turning):
    """The true vdot_b of 1.5 s before each ping, applied with σ = 3 mm/s² at every ping: at its own
    time (accel_lag_s = 1.5) the innovations' mean NIS lies inside the 95 % bounds of χ² with 3
    degrees of freedom and the gate refuses none; applied as the ping's (None) or 1 s off it
    contradicts the IMU on the turns (measured: mean NIS 2.8 at its time, 5.7 and 4.7 off it)."""
    nc, d = turning
    est = _Delayed(d["truth"], 1.5)

    def run(lag):
        r = run_filter(d, nc, mode="accel_update", estimator=est.predict, accel_sigma=0.003, accel_lag_s=lag)
        return r["accel_nis"], r["rejected"]

    nis, refused = run(1.5)
    lo, hi = chi2.ppf([0.025, 0.975], 3 * len(nis)) / len(nis)
    assert len(nis) > 90 and lo < nis.mean() < hi and refused == 0, (nis.mean(), lo, hi, refused)
    for lag in (None, 0.5):
        nis, refused = run(lag)
        assert nis.mean() > hi and refused >= 5, (lag, nis.mean(), hi, refused)
    with pytest.raises(NavigationError, match="accel_lag_s"):
        run_filter(d, nc, mode="accel_update", estimator=est.predict, accel_lag_s=-1.0)


def test_in_an_outage_the_lag_changes_nothing(turning):
    """The windows of an outage hold the estimator's own output, where a lag calibrated on measured
    windows does not hold: bridge and accel update through an outage are the same with a lag as
    without, to the bit."""
    nc, d = turning
    est = _Delayed(d["truth"], 1.5)
    for mode in ("bridge", "accel_update"):
        runs = [
            run_filter(d, nc, outage=(40.0, 70.0), mode=mode, estimator=est.predict, accel_lag_s=lag)
            for lag in (None, 1.5)
        ]
        for key in ("pos_ned_m", "vel_ned_mps", "P_diag"):
            np.testing.assert_array_equal(runs[0][key], runs[1][key])
