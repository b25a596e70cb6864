"""A kinematic estimator for DVL outages: the ocean current seen through the vehicle's turns.

Over ground, an AUV's body-frame velocity is its velocity through the water plus the ocean
current, constant in NED, projected into the body frame: v_b = v_w,b + C_nbᵀ c. When the vehicle
turns, the second term turns with it, so v_b changes although the vehicle flies steadily through
the water (a figure-eight in a 0.2 m/s current changes its body sway by ±0.2 m/s), and a turning
vehicle side-slips through the water roughly in proportion to its yaw rate (sway ≈ v_0 + k r).
The model here, fitted by least squares to the last `window` DVL velocities of a window:

    v_b(t_i) = v_w + C_nb(t_i)ᵀ [c_n, c_e, 0] + k r(t_i) e_y

(unknowns: v_w [3] body FRD m/s, the horizontal current c [2] NED m/s, k [m/s per rad/s]), with
C_nb(t_i) = Rz(ψ(t_i) − ψ_now) C_nb,now (the heading in the window from the gyro's rate about NED
down, integrated back from now; roll and pitch held at now's) and r the gyro's yaw rate (body z,
its mean over the AVERAGE_S before t_i), both from the gyro's rates less the filter's estimate of
its bias (context["gyro_bias_radps"]). c and k are drawn towards 0 (ridge priors of CURRENT_PRIOR_MPS and
SIDESLIP_PRIOR against the DVL's noise NOISE_MPS), so a straight run, which cannot tell the current
from the water velocity, gives the held velocity, as the zero predictor does. The estimate is the
model's mean acceleration from the window's newest stamp to the context's last IMU sample (the
ping being bridged), (v_b(t_now) − v_b(t_newest)) / (t_now − t_newest): a bridge that integrates
it telescopes to the model's velocity change since the outage began, so the gyro's noise in r
does not accumulate (the filter's trapezoid lags it by half a ping interval, which does not
accumulate either). It needs the
navigation filter's context (estimation.interface: the IMU samples over the window and the
attitude); without one (windows from a dataset) it answers 0 for every window, the zero
predictor's estimate. Frames and units: body FRD, NED, m/s, rad/s, s.
"""

from __future__ import annotations

import numpy as np

#: the DVL's velocity noise the ridge priors are weighed against [m/s]
NOISE_MPS = 0.02
#: prior σ of each horizontal current component [m/s]
CURRENT_PRIOR_MPS = 0.3
#: prior σ of the sideslip gain k [m/s per rad/s]
SIDESLIP_PRIOR = 5.0
#: the yaw rate at a time is the gyro's mean over this long before it [s]
AVERAGE_S = 0.1


class CurrentSideslip:
    """The current-and-sideslip model (module doc) on the last `window` DVL velocities (at least 10
    pings: the fit has 6 unknowns)."""

    needs_context = True  # without the filter's context it answers 0 (estimation.interface)

    def __init__(self, window: int = 60):
        if window < 10:
            raise ValueError(f"the current model needs a window of at least 10 pings, got {window}")
        self.window = int(window)
        self.name = f"current{self.window}"

    def fit(self, X, t, valid, y):
        return self

    def predict(self, X, t, valid, context=None):
        """(vdot_b [M, 3] m/s², available [M]); with `context` (the filter's, M = 1) the model's
        estimate, without it 0 (module doc)."""
        X, t, valid = np.asarray(X, float), np.asarray(t, float), np.asarray(valid, bool)
        a = np.zeros((len(X), 3))
        if context is None:
            return a, np.ones(len(X), bool)
        if len(X) != 1:
            raise ValueError(f"the current model takes one window with a context, got {len(X)}")
        imu = context["imu"]
        # the filter's gyro bias estimate off the samples (a consumer MEMS turn-on bias, 1000 deg/h,
        # would turn the current by 50 deg over a window and an outage)
        w = np.asarray(imu["angular_rate_radps"], float) - np.asarray(context.get("gyro_bias_radps", np.zeros(3)))
        t_imu, C_now = imu["time_s"], context["C_nb"]
        track = gyro_track(t_imu, w, C_now)  # integrated once for the fit and the model
        n = self.window
        sol = fit_current_sideslip(X[0, -n:], t[0, -n:], valid[0, -n:], t_imu, w, C_now, track)
        if sol is None:
            return np.full((1, 3), np.nan), np.zeros(1, bool)
        t_new, t_now = float(t[0, -1]), float(t_imu[-1])
        if t_now <= t_new:  # no IMU sample after the window: no interval to give a change over
            return a, np.ones(1, bool)
        v = model_velocity(sol, t_imu, w, C_now, [t_new, t_now], track)
        a[0] = (v[1] - v[0]) / (t_now - t_new)
        return a, np.ones(1, bool)


def _heading_change(t_imu, w_imu, C_now):
    """ψ(t) − ψ_now [rad] at the IMU stamps: the gyro's rate about NED down (C_nb's third row, roll
    and pitch at now's, times ω_b) integrated back from the last sample (trapezoid)."""
    rate = np.asarray(w_imu, float) @ np.asarray(C_now, float)[2]
    steps = 0.5 * (rate[1:] + rate[:-1]) * np.diff(t_imu)
    return -np.r_[np.cumsum(steps[::-1])[::-1], 0.0]


def gyro_track(t_imu, w_imu, C_now):
    """The gyro over a window as the fit and the model read it, integrated once: (t_imu [K] s,
    ψ − ψ_now at those stamps [rad] (_heading_change), the running sum of the body-z rate [K + 1]
    rad/s)."""
    t_imu, w_imu = np.asarray(t_imu, float), np.asarray(w_imu, float)
    return t_imu, _heading_change(t_imu, w_imu, C_now), np.r_[0.0, np.cumsum(w_imu[:, 2])]


def _gyro_at(track, tq):
    """(ψ − ψ_now [rad], the body-z rate [rad/s]) of a gyro_track at times tq: the rate its mean over
    the AVERAGE_S before each (the same trailing mean at every time, the last ping included, which
    has no samples after it)."""
    t_imu, psi, c = track
    hi = np.clip(np.searchsorted(t_imu, tq + 1e-9, side="right"), 1, len(t_imu))
    lo = np.minimum(np.searchsorted(t_imu, tq - AVERAGE_S + 1e-9), hi - 1)
    return np.interp(tq, t_imu, psi), (c[hi] - c[lo]) / (hi - lo)


def fit_current_sideslip(X, t, valid, t_imu, w_imu, C_now, track=None):
    """(v_w [3] body FRD m/s, c [3] NED m/s with c_d = 0, k [m/s per rad/s]) of the module doc's model
    fitted to one window (X [N, 3] body velocities at t [N], valid [N]) given the IMU's stamps t_imu
    [K] and rates w_imu [K, 3] (body FRD, rad/s) over it and the attitude now C_now [3, 3] (track: their
    gyro_track, where the caller has it); None with fewer than 10 valid pings or IMU samples that do
    not cover the window."""
    t_imu = np.asarray(t_imu, float)
    ok = valid & np.isfinite(X).all(1)
    if ok.sum() < 10 or len(t_imu) < 2 or t_imu[0] > t[ok][0] + 0.5 or t_imu[-1] < t[ok][-1] - 1e-9:
        return None
    ti, y = t[ok], X[ok]
    dpsi, r = _gyro_at(track or gyro_track(t_imu, w_imu, C_now), ti)
    n = len(ti)
    Ct = np.asarray(C_now, float).T
    # C(t_i)ᵀ c = C_nowᵀ Rz(Δψ_i)ᵀ c: the columns of c_n and c_e
    col_n = np.stack([np.cos(dpsi), -np.sin(dpsi), np.zeros(n)], -1) @ Ct.T
    col_e = np.stack([np.sin(dpsi), np.cos(dpsi), np.zeros(n)], -1) @ Ct.T  # (C_nowᵀ x)ᵀ = xᵀ C_now
    A = np.zeros((n, 3, 6))
    A[:, :, :3] = np.eye(3)
    A[:, :, 3], A[:, :, 4] = col_n, col_e
    A[:, 1, 5] = r
    A = A.reshape(3 * n, 6)
    prior = np.array(
        [0.0, 0.0, 0.0, NOISE_MPS / CURRENT_PRIOR_MPS, NOISE_MPS / CURRENT_PRIOR_MPS, NOISE_MPS / SIDESLIP_PRIOR]
    )
    x = np.linalg.solve(A.T @ A + np.diag(prior**2), A.T @ y.reshape(-1))
    return x[:3], np.array([x[3], x[4], 0.0]), float(x[5])


def model_velocity(sol, t_imu, w_imu, C_now, tq, track=None) -> np.ndarray:
    """v_b [len(tq), 3] body FRD m/s of a fitted model (fit_current_sideslip) at times tq inside the
    IMU samples t_imu [K], rates w_imu [K, 3] (module doc's model, heading from the gyro as in the
    fit; track: their gyro_track, where the caller has it)."""
    v_w, c, k = sol
    tq = np.atleast_1d(np.asarray(tq, float))
    dpsi, r = _gyro_at(track or gyro_track(t_imu, w_imu, C_now), tq)
    rot = np.stack(
        [c[0] * np.cos(dpsi) + c[1] * np.sin(dpsi), -c[0] * np.sin(dpsi) + c[1] * np.cos(dpsi), np.zeros(len(tq))], -1
    )
    v = v_w + rot @ np.asarray(C_now, float)  # C_nowᵀ Rz(Δψ)ᵀ c, row by row
    v[:, 1] += k * r
    return v
