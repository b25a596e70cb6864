"""Scoring a navigation run against the simulated truth (NED position and velocity, SI units),
shared by the stress grid (stress/navigation.py) and `auvsim navigate`."""

from __future__ import annotations

import numpy as np

from auvsim import frames
from auvsim.navigation.timing import truth_at


def score_run(r: dict, tr: dict, start: float, end: float) -> dict:
    """Error metrics of one filter run (navigation.filter.run_filter's answer) against the truth
    group `tr`, between `start` and `end` [s]: horizontal position error [m] at both ends and in %
    of the horizontal distance travelled, position and velocity RMSE (NED, m and m/s), vertical and
    velocity error at the end, the position-velocity NEES at the end (6 degrees of freedom), the
    refused pseudo-measurements, the horizontal error each second (growth_m), and, for the
    caller, the velocity error [m/s] and time [s] of each sample inside (_vel_error, _t)."""
    t = r["time_s"]
    v_true = frames.apply(frames.quat_to_rotmat(tr["q_nb"]), tr["v_b_mps"])
    kt = np.clip(np.searchsorted(tr["time_s"], t), 0, len(tr["time_s"]) - 1)
    e = r["pos_ned_m"] - tr["pos_ned_m"][kt]
    eh = np.hypot(e[:, 0], e[:, 1])
    ev = r["vel_ned_mps"] - v_true[kt]
    half = 0.5 * float(np.median(np.diff(t)))
    # the last sample before the first DVL ping after the end (a ping stamped `end` is processed once
    # the IMU reaches it, and corrects position through P's correlations)
    k0, k1 = int(np.searchsorted(t, start - half)), int(np.searchsorted(t, end - half)) - 1
    inside = slice(k0, k1 + 1)
    path = tr["pos_ned_m"][kt[inside], :2]
    travelled = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
    x = np.r_[e[k1], ev[k1]]
    secs = np.r_[np.searchsorted(t, start + np.arange(0, end - start, 1.0) - half), k1]
    return {
        "pos_error_start_m": float(eh[k0]),
        "pos_error_end_m": float(eh[k1]),
        "pos_error_pct_dt": float(100 * eh[k1] / travelled) if travelled > 0 else None,
        "pos_rmse_m": float(np.sqrt(np.mean(eh[inside] ** 2))),
        "vel_rmse_mps": float(np.sqrt(np.mean(np.sum(ev[inside] ** 2, 1)))),
        "vertical_error_end_m": float(abs(e[k1, 2])),
        "vel_error_end_mps": float(np.linalg.norm(ev[k1])),
        "nees_end": float(x @ np.linalg.solve(r["P_pos_vel"][k1], x)),
        "rejected": int(r["rejected"]),
        "bridge_held": int(r.get("bridge_held", 0)),
        "growth_m": [float(v) for v in eh[secs]],
        "_vel_error": np.linalg.norm(ev[inside], axis=1),
        "_t": t[inside],
    }


def bridge_z2(r: dict, tr: dict, clone: bool = True) -> float | None:
    """How well a run's bridge σ stated its errors: the mean over its bridge updates (run_filter's
    bridge_log) of |applied − true|² / (3 σ(τ)²), the true body velocity (its change since the first
    outage ping, with the clone; the first update, zero by construction there, left out) from the
    truth group `tr` at the updates' stamps [m/s, body FRD]. About 1 where σ(τ) is the error's RMS
    per axis, above 1 where the bridge claims more than it knows; None without updates to score."""
    log = np.asarray(r.get("bridge_log", np.zeros((0, 5))), float).reshape(-1, 5)
    first = 1 if clone else 0
    if len(log) <= first:
        return None
    v_true = truth_at(tr, log[:, 0], "v_b_mps")
    if clone:
        v_true = v_true - v_true[0]
    err = log[first:, 1:4] - v_true[first:]
    return float(np.mean(np.sum(err**2, axis=1) / (3.0 * log[first:, 4] ** 2)))
