"""When an estimator's acceleration holds: the lag behind its newest DVL sample, calibrated on truth.

An estimator answers at a ping with vdot_b, but not necessarily the vdot_b of that ping's time.
Least squares over N pings Δt apart fits a line through the window, so its slope is the
acceleration at the window's centre, (N − 1) Δt / 2 before the newest sample (exact for a quadratic
velocity). A model trained on sea data as recorded learned the lead of that DVL over its labels
(about 1.5 s on most Snapir recordings), and one trained to predict the newest ping's label
extrapolates. An INS that applies such an estimate as the present acceleration compares it with
the wrong IMU sample: on a turn the difference is the acceleration's change over the lag.

`calibrate_lag` finds the lag τ ≥ 0 that minimises the estimator's RMSE against the true vdot_b
(a truth group at the simulation rate) at t_newest − τ over a calibration set, and that RMSE: the
accel update (navigation.filter.run_filter, accel_lag_s) then applies each estimate at its own
time with that σ. Body FRD, m/s², s.
"""

from __future__ import annotations

import numpy as np

#: the lags searched [s]: 0 to 3 s (a 4-ping window's span) by 0.05 s
LAGS_S = np.round(np.arange(0.0, 3.0 + 1e-9, 0.05), 10)


def truth_at(truth: dict, t_s: np.ndarray, field: str = "vdot_b_mps2") -> np.ndarray:
    """A truth field [..., 3] at times t_s [...] (s), linear between truth samples (default the
    true vdot_b, m/s², body FRD; "v_b_mps": the body-frame ground velocity, m/s)."""
    tt, x = truth["time_s"], truth[field]
    return np.stack([np.interp(t_s, tt, x[:, k]) for k in range(x.shape[1])], -1)


def calibrate_lag(
    a: np.ndarray, ok: np.ndarray, t_newest: np.ndarray, tid: np.ndarray, truths: dict, lags=LAGS_S
) -> tuple[float, float, float]:
    """(lag [s], RMSE at it, RMSE at lag 0) [m/s², all axes pooled] of estimates a [M, 3] (answered
    where ok [M]) made at windows whose newest sample is at t_newest [M] (s) of trajectory tid [M],
    against the true vdot_b of truths[tid] (truth groups) at t_newest − lag; the smallest lag of the
    least RMSE. A lag would put an estimate before the trajectory's start: that window is left out
    at every lag, so every lag is scored on the same windows."""
    ok = np.asarray(ok, bool)
    a, t_newest, tid = np.asarray(a, float)[ok], np.asarray(t_newest, float)[ok], np.asarray(tid)[ok]
    lags = np.asarray(lags, float)
    if len(a) == 0:
        raise ValueError("calibrate_lag: no answered window")
    if lags.ndim != 1 or len(lags) == 0 or np.any(lags < 0) or lags[0] != 0:
        raise ValueError("calibrate_lag: lags must start at 0 and be >= 0")
    starts = np.array([truths[k]["time_s"][0] for k in tid])
    keep = t_newest - lags[-1] >= starts
    if not keep.any():
        raise ValueError("calibrate_lag: every window is shorter than the longest lag after its trajectory's start")
    a, t_newest, tid = a[keep], t_newest[keep], tid[keep]
    sq = np.zeros(len(lags))
    for k in np.unique(tid):
        m = tid == k  # every lag at once: the truth at [windows, lags, 3]
        sq += np.sum((a[m][:, None] - truth_at(truths[k], t_newest[m][:, None] - lags[None])) ** 2, axis=(0, 2))
    rmse = np.sqrt(sq / a.size)
    i = int(np.argmin(rmse))
    return float(lags[i]), float(rmse[i]), float(rmse[0])
