"""Calibrate the DVL model to a recording: `python -m auvsim.calibration.dvl --data FILE.h5 --out DIR`.

Fits, per trajectory and pooled, the DVL error terms of `dvl.DVLConfig` from
the DVL velocities and the reference navigation (truth) of an auvsim dataset
(an imported sea recording or a generated dataset). Model, body FRD, with the
DVL's nominal mounting M (identity for the sea imports):

    y(t) = M (1 + s) R(δ)ᵀ Mᵀ (v_b(t − τ) + ω_b(t − τ) × r) + n(t)

y: the DVL velocity (dvl/velocity_body_mps, m/s) stamped t; v_b, ω_b: the
reference body velocity and rate interpolated at t − τ; τ the latency (the
config's signed meaning: stamp = measurement time + latency, so a DVL ahead
of its reference has τ < 0); r the lever arm (m); δ the misalignment
(roll, pitch, yaw, ZYX, deg); s the scale factor; n the residual noise.
τ by a grid search over the residual RMS refined by a parabola; the other
terms by nonlinear least squares at that τ. Uncertainties: the larger of a bootstrap
over segments (resampled with replacement, τ refitted each time) and the
formal least-squares error. A term whose uncertainty is beyond the limit in
DETERMINED_LIMITS is reported as
undetermined (null) with the reason, not as a number.

Writes DIR/calibration.json (top level: latency_s, lever_arm_m,
misalignment_rpy_deg, scale_factor, noise_mps, per_trajectory with each entry's
dvl_fingerprint, data: the file fitted),
DIR/dvl.toml (a [dvl] section for generate.py --config) and DIR/report.md
with figures.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from auvsim import console, frames
from auvsim.data.reader import DatasetError, open_dataset

#: bootstrap standard deviation beyond which a term is "not determined by the data"
DETERMINED_LIMITS = {"latency_s": 0.25, "lever_arm_m": 0.3, "misalignment_rpy_deg": 0.5, "scale_factor": 0.01}
SHIFT_GRID_S = np.round(np.arange(-3.0, 3.0 + 1e-9, 0.05), 10)
MIN_PINGS = 60  # a trajectory needs at least this many locked pings
SEGMENT_S = 40.0  # bootstrap segment length
BOOTSTRAP = 40  # bootstrap resamples
EDGE_S = 3.5  # pings this close to the reference's ends are not used


class CalibrationError(ValueError):
    """Data that cannot be calibrated; the message names the file, trajectory or field."""


# ------------------------------------------------------------------ data
def body_rates(t_s: np.ndarray, q_nb: np.ndarray) -> np.ndarray:
    """Body rates ω_b [K, 3] (rad/s, FRD) from attitude quaternions q_nb [K, 4] (w, x, y, z) at t_s:
    the rotation vector of C_kᵀ C_k+1 over each interval, assigned to its midpoint and interpolated."""
    R = Rotation.from_quat(np.column_stack([q_nb[:, 1:], q_nb[:, :1]]))
    w_mid = (R[:-1].inv() * R[1:]).as_rotvec() / np.diff(t_s)[:, None]
    t_mid = 0.5 * (t_s[:-1] + t_s[1:])
    return np.column_stack([np.interp(t_s, t_mid, w_mid[:, i]) for i in range(3)])


def dvl_fingerprint(dvl: dict) -> str:
    """SHA-256 (hex, first 16 digits) of a trajectory's DVL stamps and body velocities as float64:
    ties a calibration to the data it was fitted on, whatever file holds them."""
    h = hashlib.sha256()
    for key in ("time_s", "velocity_body_mps"):
        h.update(np.ascontiguousarray(dvl[key], dtype="<f8").tobytes())
    return h.hexdigest()[:16]


class Track:
    """One trajectory's DVL pings and reference, ready for fitting (SI, body FRD)."""

    def __init__(self, tid: str, dvl: dict, truth: dict, mounting: np.ndarray):
        self.tid = tid
        if "v_b_mps" not in truth or "q_nb" not in truth:
            raise CalibrationError(f"trajectory {tid}: no reference velocity (truth/v_b_mps and truth/q_nb needed)")
        if "velocity_body_mps" not in dvl:
            raise CalibrationError(f"trajectory {tid}: no DVL velocity (dvl/velocity_body_mps)")
        self.t_ref = np.asarray(truth["time_s"], float)
        self.v_ref = np.asarray(truth["v_b_mps"], float)
        self.w_ref = (
            np.asarray(truth["w_b_radps"], float)
            if "w_b_radps" in truth
            else body_rates(self.t_ref, np.asarray(truth["q_nb"], float))
        )
        y = np.asarray(dvl["velocity_body_mps"], float)
        t = np.asarray(dvl["time_s"], float)
        self.fingerprint = dvl_fingerprint(dvl)
        lock = np.asarray(dvl.get("bottom_lock", np.ones(len(t))), bool) & np.isfinite(y).all(1)
        self.lock = lock
        self.t_all = t
        inside = (t >= self.t_ref[0] + EDGE_S) & (t <= self.t_ref[-1] - EDGE_S)
        keep = lock & inside
        if keep.sum() < MIN_PINGS:
            raise CalibrationError(
                f"trajectory {tid}: {int(keep.sum())} usable DVL pings with bottom lock, "
                f"the fit needs at least {MIN_PINGS}"
            )
        self.t, self.y = t[keep], y[keep]
        self.M = mounting

    def reference(self, tau: float, idx=None):
        """(v_b, ω_b) [K, 3] at the measured instants t − τ of the kept pings (or a subset idx)."""
        tq = (self.t if idx is None else self.t[idx]) - tau
        v = np.column_stack([np.interp(tq, self.t_ref, self.v_ref[:, i]) for i in range(3)])
        w = np.column_stack([np.interp(tq, self.t_ref, self.w_ref[:, i]) for i in range(3)])
        return v, w

    def lock_statistics(self) -> dict:
        lock = self.lock
        runs, n = [], 0
        for ok in lock:
            if not ok:
                n += 1
            elif n:
                runs.append(n)
                n = 0
        if n:
            runs.append(n)
        dt = float(np.median(np.diff(self.t_all))) if len(self.t_all) > 1 else float("nan")
        return {
            "pings": int(len(lock)),
            "bottom_lock_fraction": float(lock.mean()),
            "outages": len(runs),
            "outage_mean_s": float(np.mean(runs) * dt) if runs else 0.0,
            "outage_max_s": float(max(runs) * dt) if runs else 0.0,
        }


# ------------------------------------------------------------------ model
def predict(theta: np.ndarray, v: np.ndarray, w: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Model DVL velocity [K, 3] for θ = [s, δ_roll, δ_pitch, δ_yaw (deg), r_x, r_y, r_z (m)]."""
    s, mis, r = theta[0], theta[1:4], theta[4:7]
    A = (1 + s) * M @ frames.rpy_deg_to_rotmat(mis).T @ M.T
    return (v + np.cross(w, r)) @ A.T


def jacobian(v, w) -> np.ndarray:
    """[3K, 7] Jacobian of the small-angle model y − v ≈ s v + v × δ + ω × r (δ in rad)."""
    J = np.zeros((len(v), 3, 7))
    J[:, :, 0] = v
    # v × δ = S(v) δ with S(v) = [[0, −v_z, v_y], [v_z, 0, −v_x], [−v_y, v_x, 0]]
    J[:, 0, 2], J[:, 0, 3] = -v[:, 2], v[:, 1]
    J[:, 1, 1], J[:, 1, 3] = v[:, 2], -v[:, 0]
    J[:, 2, 1], J[:, 2, 2] = -v[:, 1], v[:, 0]
    # ω × r = S(ω) r
    J[:, 0, 5], J[:, 0, 6] = -w[:, 2], w[:, 1]
    J[:, 1, 4], J[:, 1, 6] = w[:, 2], -w[:, 0]
    J[:, 2, 4], J[:, 2, 5] = -w[:, 1], w[:, 0]
    return J.reshape(-1, 7)


def _linear_fit(y, v, w):
    """Small-angle linear least squares: y − v ≈ s v + v × δ + ω × r (δ in rad); θ as in predict."""
    theta, *_ = np.linalg.lstsq(jacobian(v, w), (y - v).ravel(), rcond=None)
    theta[1:4] = np.rad2deg(theta[1:4])
    return theta


def formal_std(y, v, w, res) -> np.ndarray:
    """Least-squares standard errors of θ (deg for δ) from the linear model's Jacobian and the residual
    variance: large where the data barely constrain a term (no rotation: lever arm; no sway or heave
    velocity: roll misalignment)."""
    J = jacobian(v, w)
    cov = np.linalg.pinv(J.T @ J) * float(np.mean(res**2))
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    sd[1:4] = np.rad2deg(sd[1:4])
    return sd


def _gather(tracks, tau, idx=None):
    ys, vs, ws = [], [], []
    for k, tr in enumerate(tracks):
        sel = None if idx is None else idx[k]
        v, w = tr.reference(tau, sel)
        vs.append(v)
        ws.append(w)
        ys.append(tr.y if sel is None else tr.y[sel])
    return np.concatenate(ys), np.concatenate(vs), np.concatenate(ws)


def fit_at(tracks, tau, idx=None, exact=True):
    """θ and residuals [K, 3] at latency τ (pooled over tracks, all with the same mounting)."""
    y, v, w = _gather(tracks, tau, idx)
    M = tracks[0].M
    theta = _linear_fit(y, v, w)
    if exact:
        theta = least_squares(lambda th: (predict(th, v, w, M) - y).ravel(), theta, method="lm").x
    return theta, y - predict(theta, v, w, M)


def fit_latency(tracks, idx=None, grid=SHIFT_GRID_S):
    """Latency [s] minimising the residual RMS of the linear fit, and the RMS curve over the grid."""
    rms = np.array([np.sqrt(np.mean(fit_at(tracks, tau, idx, exact=False)[1] ** 2)) for tau in grid])
    i = int(np.argmin(rms))
    tau = float(grid[i])
    if 0 < i < len(grid) - 1:  # parabola through the minimum and its neighbours
        a, b, c = rms[i - 1], rms[i], rms[i + 1]
        den = a - 2 * b + c
        if den > 0:
            tau += 0.5 * (a - c) / den * (grid[1] - grid[0])
    return tau, rms


def noise_statistics(res: np.ndarray, rate_hz: float) -> dict:
    """Per-axis σ [m/s] of the residual, its lag-1 autocorrelation and whether it is white
    (|ρ1| < 2.5/√K); for correlated axes a first-order Gauss–Markov time constant −Δt/ln ρ1 [s]."""
    K = len(res)
    rho = [float(np.corrcoef(res[:-1, i], res[1:, i])[0, 1]) for i in range(3)]
    white = [abs(r) < 2.5 / math.sqrt(K) for r in rho]
    tau = [None if wh or r <= 0 else float(-1.0 / (rate_hz * math.log(r))) for r, wh in zip(rho, white)]
    return {
        "value": [float(x) for x in res.std(axis=0)],
        "lag1_autocorrelation": rho,
        "white": white,
        "gauss_markov_tau_s": tau,
    }


def _segments(track: Track) -> list[np.ndarray]:
    edges = np.arange(track.t[0], track.t[-1] + SEGMENT_S, SEGMENT_S)
    segs = [np.flatnonzero((track.t >= a) & (track.t < b)) for a, b in zip(edges[:-1], edges[1:])]
    return [s for s in segs if len(s)]


def bootstrap(tracks, tau0: float, rng: np.random.Generator, n: int = BOOTSTRAP) -> np.ndarray:
    """[n, 8] of (τ, θ) refitted on segment resamples (τ on a local grid around τ0)."""
    grid = np.round(tau0 + np.arange(-0.6, 0.6 + 1e-9, 0.05), 10)
    segs = [_segments(tr) for tr in tracks]
    out = []
    for _ in range(n):
        idx = [np.concatenate([s[j] for j in rng.integers(0, len(s), len(s))]) for s in segs]
        tau, _ = fit_latency(tracks, idx, grid)
        theta, _ = fit_at(tracks, tau, idx, exact=False)
        out.append(np.concatenate([[tau], theta]))
    return np.array(out)


def calibrate_tracks(tracks, seed: int = 0) -> dict:
    """Pooled fit of the tracks: values, bootstrap std and determinacy of every term."""
    tau, rms_curve = fit_latency(tracks)
    theta, res = fit_at(tracks, tau)
    _, res0 = fit_at(tracks, 0.0)
    y, v, _ = _gather(tracks, 0.0)
    boot = bootstrap(tracks, tau, np.random.default_rng(seed))
    # uncertainty: the larger of the bootstrap spread and the formal least-squares error (the
    # bootstrap alone misses terms that nearly degenerate data pin to an arbitrary value)
    yv, vv, wv = _gather(tracks, tau)
    sd = np.maximum(boot.std(axis=0), np.concatenate([[0.0], formal_std(yv, vv, wv, res)]))
    rate = 1.0 / float(np.median(np.diff(tracks[0].t)))

    def term(key, vals, sds):
        lim = DETERMINED_LIMITS[key]
        det = [bool(s <= lim) for s in sds]
        value = [float(x) if d else None for x, d in zip(vals, det)]
        out = {
            "value": value if len(value) > 1 else value[0],
            "std": [float(s) for s in sds] if len(sds) > 1 else float(sds[0]),
            "determined": det if len(det) > 1 else det[0],
        }
        if not all(det):
            out["note"] = (
                f"std above {lim} for the null entries: the data do not determine them "
                "(lever arm: too little rotation; roll misalignment: little sway/heave velocity)"
            )
        return out

    return {
        "latency_s": term("latency_s", [tau], [sd[0]]),
        "lever_arm_m": term("lever_arm_m", theta[4:7], sd[5:8]),
        "misalignment_rpy_deg": term("misalignment_rpy_deg", theta[1:4], sd[2:5]),
        "scale_factor": term("scale_factor", [theta[0]], [sd[1]]),
        "noise_mps": noise_statistics(res, rate),
        "_diagnostics": {
            "shift_grid_s": SHIFT_GRID_S.tolist(),
            "rms_vs_latency_mps": rms_curve.tolist(),
            "residual_rms_at_zero_mps": np.sqrt((res0**2).mean(0)).tolist(),
            "residual_rms_fitted_mps": np.sqrt((res**2).mean(0)).tolist(),
            "pings": int(len(y)),
            "rate_hz": rate,
        },
        "_residuals": (res0, res),
    }


# ------------------------------------------------------------------ ids and I/O
def select_ids(all_ids: list[str], spec: str | None) -> list[str]:
    """Trajectory ids from '1-7', '1,3,8-10' (matched to the trailing number of each id) or exact ids."""
    if not spec:
        return list(all_ids)
    num = {}
    for tid in all_ids:
        m = re.search(r"(\d+)$", tid)
        if m:
            num.setdefault(int(m.group(1)), tid)
    out = []
    for part in filter(None, (p.strip() for p in spec.split(","))):
        if part in all_ids:
            out.append(part)
            continue
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not m:
            raise CalibrationError(f"--trajectories: {part!r} is neither a trajectory id nor a number range")
        a, b = int(m.group(1)), int(m.group(2) or m.group(1))
        for k in range(a, b + 1):
            if k not in num:
                raise CalibrationError(f"--trajectories: no trajectory numbered {k} (ids: {all_ids[:5]}…)")
            out.append(num[k])
    return list(dict.fromkeys(out))


def load_tracks(path, spec: str | None = None) -> list[Track]:
    ds = open_dataset(path)
    try:
        ids = select_ids(ds.trajectories(), spec)
        mount = np.asarray(ds.config.get("dvl", {}).get("mounting_rpy_deg", [0.0, 0.0, 0.0]), float)
        M = frames.rpy_deg_to_rotmat(mount)
        tracks = []
        for tid in ids:
            d = ds.load(tid, groups=("truth", "dvl"))
            if "truth" not in d:
                raise CalibrationError(f"{path}: trajectory {tid} has no reference navigation (truth group)")
            if "dvl" not in d:
                raise CalibrationError(f"{path}: trajectory {tid} has no dvl group")
            tracks.append(Track(tid, d["dvl"], d["truth"], M))
    finally:
        ds.close()
    if not tracks:
        raise CalibrationError(f"{path}: no trajectories selected")
    return tracks


def dvl_toml(result: dict, source: str, randomise: dict | None = None, noise: list | None = None) -> str:
    """A [dvl] section reproducing the calibration: latency, lever arm, misalignment, scale (determined
    terms only), the Janus noise fitted to the x residual and per-axis extra noise for the rest."""
    lines = [f"# made by: {source}", "[dvl]"]

    def fmt(key, value, rnd):
        if rnd is not None:
            return f"{key} = {json.dumps(rnd)}"
        return f"{key} = {json.dumps(value)}"

    rnd = randomise or {}
    for key in ("latency_s", "scale_factor"):
        v = result[key]["value"]
        if v is not None:
            lines.append(fmt(key, round(v, 4), rnd.get(key)))
    for key in ("lever_arm_m", "misalignment_rpy_deg"):
        v = result[key]["value"]
        vals = [round(x, 4) if x is not None else 0.0 for x in v]
        lines.append(fmt(key, vals, rnd.get(key)))
        if any(x is None for x in v):
            lines.append(f"# {key}: undetermined entries set to 0")
    sx, sy, sz = noise if noise is not None else result["noise_mps"]["value"]
    s_h = sx
    # 30° Janus: beam noise σ_b = √2 sin 30° σ_h gives σ_h in x and y and σ_b/(2 cos 30°) = 0.408 σ_h in z
    z_part = s_h * math.sqrt(2) * 0.5 / (2 * math.cos(math.radians(30)))
    lines.append(f"horizontal_noise_mps = {round(s_h, 4)}")
    lines.append(
        f"axis_noise_mps = {json.dumps([0.0, round(math.sqrt(max(sy**2 - s_h**2, 0)), 4), round(math.sqrt(max(sz**2 - z_part**2, 0)), 4)])}"
    )
    taus = [t for t in result["noise_mps"]["gauss_markov_tau_s"][1:] if t is not None]
    if taus:
        lines.append(f"axis_noise_tau_s = {round(float(np.median(taus)), 2)}")
    return "\n".join(lines) + "\n"


def _figures(out: Path, pooled: dict, tracks) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    diag = pooled["_diagnostics"]
    fig, ax = plt.subplots(figsize=(6.4, 4))
    ax.plot(diag["shift_grid_s"], diag["rms_vs_latency_mps"], label="pooled residual RMS (linear fit)")
    ax.axvline(pooled["latency_s"]["value"] or 0.0, color="k", ls="--", label="fitted latency")
    ax.set_xlabel("latency τ [s] (stamp = measurement time + τ)")
    ax.set_ylabel("DVL − model residual RMS [m/s]")
    ax.set_title("Fit quality against time shift")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fit_vs_latency.png", dpi=110)
    plt.close(fig)
    names.append("fit_vs_latency.png")

    res0, res = pooled["_residuals"]
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.4), sharey=True)
    for i, (a, lab) in enumerate(zip(axes, "xyz")):
        lim = max(np.percentile(np.abs(res0[:, i]), 99), 1e-3)
        bins = np.linspace(-lim, lim, 50)
        a.hist(res0[:, i], bins, histtype="step", lw=1.5, label="τ = 0, no error terms")
        a.hist(res[:, i], bins, histtype="stepfilled", alpha=0.5, label="fitted model")
        a.set_xlabel(f"residual {lab} (body FRD) [m/s]")
    axes[0].set_ylabel("pings")
    axes[0].legend(fontsize=8)
    fig.suptitle("DVL residual per axis, before and after calibration")
    fig.tight_layout()
    fig.savefig(out / "residuals.png", dpi=110)
    plt.close(fig)
    names.append("residuals.png")

    tau = pooled["latency_s"]["value"] or 0.0
    _, _, w = _gather(tracks, tau)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
    for a, r, title in ((axes[0], res0, "before (τ = 0)"), (axes[1], res, "after")):
        a.plot(np.rad2deg(w[:, 2]), r[:, 1], ".", ms=2)
        a.set_xlabel("yaw rate [deg/s]")
        a.set_title(title)
    axes[0].set_ylabel("lateral residual y (body FRD) [m/s]")
    fig.suptitle("Lateral residual against yaw rate (a lever arm shows as a slope)")
    fig.tight_layout()
    fig.savefig(out / "residual_vs_yaw_rate.png", dpi=110)
    plt.close(fig)
    names.append("residual_vs_yaw_rate.png")
    return names


def calibrate(
    path, out, trajectories: str | None = None, seed: int = 0, randomise: bool = False, command: str = ""
) -> dict:
    """Calibrate and write DIR/calibration.json, DIR/dvl.toml and DIR/report.md; returns the JSON dict."""
    t0 = time.perf_counter()
    tracks = load_tracks(path, trajectories)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pooled = calibrate_tracks(tracks, seed)
    per = []
    for tr in tracks:
        r = calibrate_tracks([tr], seed)
        per.append(
            {
                "trajectory": tr.tid,
                "dvl_fingerprint": tr.fingerprint,
                **{k: r[k] for k in ("latency_s", "lever_arm_m", "misalignment_rpy_deg", "scale_factor", "noise_mps")},
                "residual_rms_at_zero_mps": r["_diagnostics"]["residual_rms_at_zero_mps"],
                "residual_rms_fitted_mps": r["_diagnostics"]["residual_rms_fitted_mps"],
                "lock": tr.lock_statistics(),
            }
        )
    result = {k: pooled[k] for k in ("latency_s", "lever_arm_m", "misalignment_rpy_deg", "scale_factor", "noise_mps")}
    result["per_trajectory"] = per
    result["data"] = str(path)
    (out / "calibration.json").write_text(json.dumps(result, indent=2, allow_nan=False))
    rnd, noise = None, None
    if randomise:
        # per-trajectory latencies differ: the pooled residual (one latency for all) overstates the
        # noise, so the section takes the median of the per-trajectory noise
        noise = np.median([p["noise_mps"]["value"] for p in per], axis=0).tolist()
        rnd = {}
        lat = [p["latency_s"]["value"] for p in per if p["latency_s"]["value"] is not None]
        if lat:
            rnd["latency_s"] = [round(min(lat), 2), round(max(lat), 2)]
    source = command or f"python -m auvsim.calibration.dvl --data {path} --out {out}" + (
        f" --trajectories {trajectories}" if trajectories else ""
    )
    (out / "dvl.toml").write_text(dvl_toml(pooled, source, rnd, noise))
    figs = _figures(out, pooled, tracks)
    wall = time.perf_counter() - t0
    d = pooled["_diagnostics"]
    lines = [
        f"# DVL calibration of `{path}`",
        "",
        f"Made by `{source}` in {wall:.1f} s.",
        "",
        f"{len(tracks)} trajectories, {d['pings']} pings with bottom lock.",
        "",
        "| term | pooled value | std (bootstrap or formal, the larger) |",
        "| --- | --- | --- |",
    ]
    for k in ("latency_s", "lever_arm_m", "misalignment_rpy_deg", "scale_factor"):
        lines.append(f"| {k} | {json.dumps(_round(pooled[k]['value']))} | {json.dumps(_round(pooled[k]['std']))} |")
    nz = pooled["noise_mps"]
    lines.append(
        f"| noise_mps (x, y, z) | {json.dumps(_round(nz['value']))} | lag-1 ρ {json.dumps(_round(nz['lag1_autocorrelation']))}, white {nz['white']} |"
    )
    lines += [
        "",
        f"Residual RMS x/y/z: {json.dumps(_round(d['residual_rms_at_zero_mps']))} m/s at τ = 0 with no "
        f"error terms, {json.dumps(_round(d['residual_rms_fitted_mps']))} m/s after the fit.",
        "",
        "| trajectory | latency [s] | lever arm [m] | misalignment [deg] | scale | noise x/y/z [m/s] | lock | outages |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for p in per:
        lines.append(
            f"| {p['trajectory']} | {_round(p['latency_s']['value'])} | {json.dumps(_round(p['lever_arm_m']['value']))} "
            f"| {json.dumps(_round(p['misalignment_rpy_deg']['value']))} | {_round(p['scale_factor']['value'])} "
            f"| {json.dumps(_round(p['noise_mps']['value']))} | {p['lock']['bottom_lock_fraction']:.3f} "
            f"| {p['lock']['outages']} |"
        )
    lines += [""] + [f"![{f}]({f})" for f in figs] + [""]
    (out / "report.md").write_text("\n".join(lines))
    result["_wall_s"] = wall
    return result


def _round(x, n=4):
    if isinstance(x, list):
        return [_round(e, n) for e in x]
    return None if x is None else round(float(x), n)


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim calibrate", description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="an auvsim dataset (imported recording or generated)")
    ap.add_argument("--trajectories", default=None, help="ids, or number ranges such as 1-7 (default: all)")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    ap.add_argument(
        "--randomise",
        action="store_true",
        help="dvl.toml gives the latency as the [min, max] of the per-trajectory fits and the "
        "median per-trajectory noise",
    )
    args = ap.parse_args(argv)
    try:
        res = calibrate(
            args.data,
            args.out,
            args.trajectories,
            args.seed,
            args.randomise,
            command="python -m auvsim.calibration.dvl " + " ".join(argv if argv is not None else sys.argv[1:]),
        )
    except (CalibrationError, DatasetError) as exc:
        return console.error("auvsim calibrate", exc)
    print(
        json.dumps(
            {
                k: res[k]["value"]
                for k in ("latency_s", "lever_arm_m", "misalignment_rpy_deg", "scale_factor", "noise_mps")
            }
            | {"wall_s": round(res["_wall_s"], 1)}
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
