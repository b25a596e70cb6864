"""An estimator's error when it is fed its own output: the bridge's σ by time in the outage.

In a DVL outage the bridge (navigation.filter, mode "bridge") integrates an estimator's
accelerations, and the estimator's next window holds the velocities it integrated, not
measured ones: its errors feed back. Its acceleration RMSE on measured windows says little
about that. `rollout_sigma` measures it the way the bridge uses it: from many starts on a
calibration set (DVL velocities measured up to the start), the estimator is run recursively
ping after ping (each window extended by v_last + a·Δt, as run_filter does) and the bridged
body velocity (trapezoid, from the true velocity at the start) is compared with the true body
velocity at each ping. The RMS over starts and the three axes at each time τ since the start is
the σ(τ) [m/s] the filter then applies to that estimator's bridged velocity (`RolloutSigma`),
in place of a σ growing linearly with the acceleration RMSE. The same rollouts give the
acceleration's σ_a(τ) [m/s²]: the RMS of the bridge error's change over each ping interval over
the interval (the mean acceleration error there), the σ of that estimator's accel update in an
outage (navigation.filter, mode "accel_update"), where its windows hold its own output too.
The starts are also split into `bins` groups by the dynamic amplitude of their last measured
window (estimation.amplitude.window_amplitude: the RMS of its finite-difference accelerations, m/s², the three axes
together; edges at the quantiles), each with its own tables: a vehicle that was turning hard when
the DVL went is given the σ of starts like it, not the σ pooled over straight runs and turns.
With `regime_pings` K the bins are keyed instead by the velocity spread of the last K measured
pings (estimation.amplitude.velocity_spread, m/s: √ of the summed variances over time), which over
half a minute tells a vehicle holding its course from one maneuvering where the finite differences
of one window are mostly DVL noise; `regime_feature` computes the same key in the filter.
Frames and units: body FRD, m/s, s.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from auvsim import frames
from auvsim.estimation.amplitude import velocity_spread, window_amplitude

#: seconds between rollout starts on each calibration trajectory
START_EVERY_S = 10.0


@dataclasses.dataclass(frozen=True)
class RolloutSigma:
    """σ(τ) [m/s] at τ = tau_s (s since the start, the last measured ping before the outage: the
    filter reads it so too; increasing); beyond the last τ it grows
    at the rate of the last 20 % of the table; never below floor."""

    tau_s: np.ndarray
    sigma_mps: np.ndarray
    starts: int
    floor: float = 0.02
    accel_mps2: np.ndarray | None = None  # σ_a at tau_s [m/s²] (NaN where undefined: the first ping)
    edges: np.ndarray | None = None  # key edges between the bins (len(bins) − 1): amplitude m/s², spread m/s
    bins: tuple = ()  # a RolloutSigma per amplitude bin, or none (pooled only)
    regime_pings: int | None = None  # bins by the velocity spread of this many pings [m/s] (module doc)

    def pick(self, amp: float | None) -> "RolloutSigma":
        """The tables of the amplitude bin of `amp` [m/s²]; the pooled ones without bins or amp."""
        if not self.bins or amp is None or not np.isfinite(amp):
            return self
        return self.bins[int(np.searchsorted(self.edges, amp, side="right"))]

    def __call__(self, tau: float, amp: float | None = None) -> float:
        if amp is not None and self.bins:
            return self.pick(amp)(tau)
        tau_s, sig = self.tau_s, self.sigma_mps
        if tau <= tau_s[-1]:
            s = float(np.interp(tau, tau_s, sig))
        else:
            i = int(0.8 * (len(tau_s) - 1))
            rate = (sig[-1] - sig[i]) / max(tau_s[-1] - tau_s[i], 1e-9)
            s = float(sig[-1] + max(rate, 0.0) * (tau - tau_s[-1]))
        return max(s, self.floor)

    def accel(self, tau: float, amp: float | None = None) -> float:
        """σ_a(τ) [m/s²]: interpolated inside the table, its last value beyond it; NaN without one."""
        if amp is not None and self.bins:
            return self.pick(amp).accel(tau)
        if self.accel_mps2 is None:
            return float("nan")
        ok = np.isfinite(self.accel_mps2)
        return float(np.interp(tau, self.tau_s[ok], self.accel_mps2[ok])) if ok.any() else float("nan")


def regime_feature(v_hist, t_hist, window: int, regime_pings: int | None = None) -> float:
    """The feature RolloutSigma's bins are keyed by, of the measured body velocities v_hist [n, 3]
    at t_hist [n] before an outage: the velocity spread of the last `regime_pings` [m/s], or without
    it the window amplitude of the last `window` (at least 2) [m/s²]; NaN where too few."""
    v_hist, t_hist = np.asarray(v_hist, float).reshape(-1, 3), np.asarray(t_hist, float)
    if regime_pings is not None:
        n = min(int(regime_pings), len(v_hist))
        return float(velocity_spread(v_hist[None, -n:], np.ones((1, n), bool))[0]) if n >= 2 else np.nan
    n = min(max(window, 2), len(v_hist))
    if n < 2:
        return np.nan
    return float(window_amplitude(v_hist[None, -n:], t_hist[None, -n:], np.ones((1, n), bool))[0])


def rollout_starts(trajectories, window: int, horizon_s: float, every_s: float = START_EVERY_S, origin: bool = False):
    """The rollout starts of `trajectories` (a list of (t [J] DVL stamps, v_meas [J, 3] measured body
    velocity, v_true [J, 3] true body velocity at the stamps)), one every `every_s` on each: (X [M,
    window, 3] the measured window up to the start, T [M, window] its stamps, V [M, h, 3] the true
    velocity at the start's ping and the h − 1 after it, TT [M, h] their stamps), h the same for every
    start (the fewest pings `horizon_s` holds on any trajectory). A start needs `window` measured
    pings before it and `horizon_s` after it. ValueError where none has. origin: also the index of
    each start's trajectory [M]. A trajectory's entries after the third (a context source) are
    not read here."""
    X, T, V, TT, run = [], [], [], [], []
    for r, (t, v_meas, v_true, *_) in enumerate(trajectories):
        t = np.asarray(t, float)
        n_h = int(np.searchsorted(t, t[0] + horizon_s)) if len(t) else 0
        step = max(int(round(every_s / max(np.median(np.diff(t)), 1e-9))), 1) if len(t) > 1 else 1
        for j in range(window - 1, len(t) - n_h - 1, step):
            X.append(v_meas[j - window + 1 : j + 1])
            T.append(t[j - window + 1 : j + 1])
            V.append(v_true[j : j + n_h + 1])
            TT.append(t[j : j + n_h + 1])
            run.append(r)
    if not X:
        raise ValueError(f"rollout: no start with {window} pings before it and {horizon_s:g} s after it")
    h = min(len(v) for v in V)  # the same number of pings for every start
    X, T = np.array(X, float), np.array(T, float)
    out = (X, T, np.array([v[:h] for v in V]), np.array([tt[:h] for tt in TT]))
    return (*out, np.array(run, np.int64)) if origin else out


def rollout_errors(predict, X, T, V, TT, context=None) -> np.ndarray:
    """err [M, h, 3] [m/s]: the bridged body velocity minus the truth at each start's pings (rollout_starts'
    X, T, V, TT; err[:, 0] = err[:, 1] = 0), `predict` fed its own output. As run_filter: at outage ping i
    the estimate comes from the window ending at ping i − 1, the bridge starts at the filter's velocity
    on the first outage ping (the truth, to the filter's σ) and then integrates the estimates by
    trapezoid; where the estimator abstains its last acceleration is held. context: for an estimator
    that takes the filter's context (estimation.interface), context(m, t_from, t_now) gives start m's
    from its window's oldest stamp to ping i, and predict is called one window at a time."""
    M, h, window = len(X), V.shape[1], X.shape[1]
    valid = np.ones((M, window), bool)
    bridge, a_prev = V[:, 1].copy(), np.zeros((M, 3))
    err = np.zeros((M, h, 3))
    for i in range(1, h):
        if context is None:
            a, ok = predict(X, T, valid)
        else:
            a, ok = np.empty((M, 3)), np.empty(M, bool)
            for m in range(M):
                am, okm = predict(X[m : m + 1], T[m : m + 1], valid[:1], context=context(m, T[m, 0], TT[m, i]))
                a[m], ok[m] = np.asarray(am)[0], bool(np.asarray(okm)[0])
        a = np.where(np.asarray(ok, bool)[:, None] & np.isfinite(a), a, a_prev)
        dt = TT[:, i] - TT[:, i - 1]
        if i > 1:
            bridge = bridge + 0.5 * (a_prev + a) * dt[:, None]
        err[:, i] = bridge - V[:, i]
        X = np.concatenate([X[:, 1:], (X[:, -1] + a * dt[:, None])[:, None]], axis=1)
        T = np.concatenate([T[:, 1:], TT[:, i, None]], axis=1)
        a_prev = a
    return err


def start_contexts(trajectories, run):
    """rollout_errors' context(m, t_from, t_now): start m's from its trajectory's fourth entry (an
    ImuContext), run [M] the trajectory of each start (rollout_starts with origin)."""

    def context(m, t_from, t_now):
        return trajectories[run[m]][3](t_from, t_now)

    return context


class ImuContext:
    """The navigation filter's context (estimation.interface) on a recorded trajectory, for the
    rollouts: its IMU samples (t [K] s, specific force f [K, 3] m/s², rate w [K, 3] rad/s, body FRD)
    from t_from to the first sample at or after t_now, and the true attitude C_nb there (the filter's
    own estimate in a run; with a heading reference close to it); no depth, and no bias estimates
    (0: the samples keep the recorded IMU's biases, which a filter would partly remove)."""

    def __init__(self, t, f, w, t_truth, q_nb):
        self.t, self.f, self.w = (np.asarray(a, float) for a in (t, f, w))
        self.t_truth, self.C = np.asarray(t_truth, float), frames.quat_to_rotmat(np.asarray(q_nb, float))

    def __call__(self, t_from: float, t_now: float) -> dict:
        a = int(np.searchsorted(self.t, t_from))
        b = min(int(np.searchsorted(self.t, t_now - 1e-9)) + 1, len(self.t))
        k = min(int(np.searchsorted(self.t_truth, self.t[b - 1] - 1e-9)), len(self.t_truth) - 1)
        imu = {"time_s": self.t[a:b], "specific_force_mps2": self.f[a:b], "angular_rate_radps": self.w[a:b]}
        zero = np.zeros(3)
        return {
            "imu": imu,
            "C_nb": self.C[k].copy(),
            "depth_m": None,
            "gyro_bias_radps": zero,
            "accel_bias_mps2": zero.copy(),
        }


def rollout_sigma(
    predict,
    trajectories,
    window: int,
    horizon_s: float,
    every_s: float = START_EVERY_S,
    bins: int = 3,
    regime_pings: int | None = None,
    context: bool = False,
):
    """RolloutSigma of `predict` (X [M, N, 3], t [M, N], valid [M, N]) -> (a [M, 3], ok [M]) over
    `trajectories` (rollout_starts: its starts, one every `every_s`; rollout_errors: its recursion);
    where the estimator abstains, its last acceleration is held (the filter would skip that ping; a
    close enough stand-in for σ). bins:
    amplitude bins (module doc; 1: pooled only; fewer where there are fewer than 10 starts a bin).
    regime_pings: bin by the velocity spread of that many measured pings before each start instead
    (each start then needs that many; regime_feature: the same key in the filter). context: the
    estimator takes the filter's context, which each trajectory's fourth entry gives (an ImuContext)."""
    k = None if regime_pings is None else int(regime_pings)
    if k is not None and k < 2:
        raise ValueError(f"rollout: regime_pings must be >= 2, got {regime_pings}")
    X, T, V, TT, run = rollout_starts(trajectories, max(window, k or 0), horizon_s, every_s, origin=True)
    M = len(X)
    if k is not None:  # the key needs k pings before each start, the estimator its window
        amp = velocity_spread(X[:, -k:], np.ones((M, k), bool))
    else:
        amp = window_amplitude(X, T, np.ones(T.shape, bool)) if window >= 2 else np.zeros(M)
    X, T = X[:, -window:], T[:, -window:]
    err = rollout_errors(predict, X, T, V, TT, start_contexts(trajectories, run) if context else None)
    tau = np.median(TT - TT[:, :1], axis=0)
    dt = np.diff(TT, axis=1)[:, 1:, None]  # the intervals ending at pings 2 … h − 1
    da = np.diff(err[:, 1:], axis=1) / dt

    def tables(sel) -> RolloutSigma:
        sigma = np.sqrt(np.mean(err[sel] ** 2, axis=(0, 2)))
        accel = np.r_[np.nan, np.sqrt(np.mean(da[sel] ** 2, axis=(0, 2)))]
        return RolloutSigma(tau[1:], sigma[1:], int(np.count_nonzero(sel)), accel_mps2=accel, regime_pings=regime_pings)

    pooled = tables(np.ones(M, bool))
    bins = max(1, min(int(bins), M // 10))
    if bins == 1:
        return pooled
    edges = np.quantile(amp, np.arange(1, bins) / bins)
    which = np.searchsorted(edges, amp, side="right")
    if np.bincount(which, minlength=bins).min() < 10:  # ties or too few starts: pooled only
        return pooled
    per_bin = tuple(tables(which == b) for b in range(bins))
    return dataclasses.replace(pooled, edges=edges, bins=per_bin)
