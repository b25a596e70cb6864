"""Does the current-and-sideslip bridge hold on sea data? Its rollout on Snapir against holding the velocity.

    python -m experiments.current_sea [--estimator out/seeds/s0/hybrid/model.pt] --write docs/navigation/current_sea.md

Each Snapir trajectory (1-10, imported into a temporary folder) is bridged from a start every
START_EVERY_S, the estimator fed its own output for HORIZON_S (navigation.rollout: as the navigation
grid calibrates a bridge's σ), and scored against the DVL velocities recorded at the later pings
(their 0.02 m/s noise is a floor under every row) and by the displacement error, the bridged
velocity's error integrated over the horizon. Every estimator bridges the same starts (each needs
WINDOW pings before it). The data hold no IMU samples: the body rates come from the post-processed
Phins attitude (1 Hz), interpolated to 100 Hz by cubic splines of roll, pitch and unwrapped yaw and
turned into body rates by the Euler kinematics, as a FOG gyro with its bias removed would give;
with `LAGS_S` the attitude is also taken that much later than the DVL's stamp (the DVL leads its
labels by about 1.45 s: docs/real_data.md). The current model has no parameter fitted to sea data
(its priors and window were set on synthetic data before this was run), so the test split 8-10 is
only scored; rows per split. `--synthetic PATH`: the same on a generated dataset (its IMU samples
and true attitude; e.g. the main job's out/pipeline/synthetic.h5). Frames and units: body FRD,
m/s, m, s.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from auvsim import frames
from auvsim.data.reader import open_dataset
from auvsim.estimation.current_model import fit_current_sideslip
from auvsim.estimation.interface import accepts_context, load_estimator
from auvsim.importers.snapir import import_snapir
from auvsim.navigation.rollout import ImuContext, rollout_errors, rollout_starts, start_contexts
from auvsim.stress.navigation import truth_runs

from .regime_folds import DEFAULT_SEA

WINDOW = 60  # pings before each start: the current model's window
HORIZON_S = 120.0
START_EVERY_S = 10.0
IMU_HZ = 100.0
LAGS_S = (0.0, 1.45)
TAUS_S = (5.0, 30.0, 60.0, 120.0)
SPLITS = {"train (1-7)": range(1, 8), "test (8-10)": range(8, 11)}


def body_rates(t, euler, lag_s: float = 0.0):
    """(t_imu [K] s, ω_b [K, 3] rad/s, q_nb [K, 4]) at IMU_HZ over t [J] from ZYX Euler angles euler
    [J, 3] (roll, pitch, yaw rad) sampled at t, taken lag_s later (the attitude at t + lag_s stamped t):
    cubic splines of the angles, yaw unwrapped, and ω_b = [φ̇ − ψ̇ sin θ, θ̇ cos φ + ψ̇ cos θ sin φ,
    −θ̇ sin φ + ψ̇ cos θ cos φ]."""
    t = np.asarray(t, float)
    ang = np.asarray(euler, float).copy()
    ang[:, 2] = np.unwrap(ang[:, 2])
    spline = CubicSpline(t - lag_s, ang, axis=0)
    t_imu = np.arange(t[0], t[-1] + 1e-9, 1.0 / IMU_HZ)
    (phi, theta, psi), (dphi, dtheta, dpsi) = spline(t_imu).T, spline(t_imu, 1).T
    w = np.stack(
        [
            dphi - dpsi * np.sin(theta),
            dtheta * np.cos(phi) + dpsi * np.cos(theta) * np.sin(phi),
            -dtheta * np.sin(phi) + dpsi * np.cos(theta) * np.cos(phi),
        ],
        -1,
    )
    return t_imu, w, frames.euler_to_quat(phi, theta, psi)


def sea_runs(root: Path, lag_s: float) -> dict:
    """{trajectory number: (DVL stamps, DVL body velocity, the same as the reference, ImuContext)}."""
    runs = {}
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "sea.h5"
        import_snapir(root, path, train="1-10", test="")
        with open_dataset(path) as ds:
            for tid in ds.trajectories():
                g = ds.load(tid, groups=("dvl", "truth"))
                dv, tr = g["dvl"], g["truth"]
                t_imu, w, q = body_rates(tr["time_s"], tr["euler_rad"], lag_s)
                ctx = ImuContext(t_imu, np.zeros_like(w), w, t_imu, q)
                v = np.asarray(dv["velocity_body_mps"], float)
                runs[int(tid.removeprefix("snapir"))] = (np.asarray(dv["time_s"], float), v, v, ctx)
    return runs


def bridge_errors(est, runs: list) -> tuple[np.ndarray, np.ndarray]:
    """(err [M, h, 3] m/s: the bridged velocity minus the recorded one, TT [M, h] s) of est over the
    starts of `runs` (rollout_starts with WINDOW pings before each)."""
    X, T, V, TT, run = rollout_starts(runs, WINDOW, HORIZON_S, START_EVERY_S, origin=True)
    n = int(getattr(est, "window", WINDOW))
    X, T = X[:, -n:], T[:, -n:]
    context = start_contexts(runs, run) if accepts_context(est) else None
    return rollout_errors(est.predict, X, T, V, TT, context), TT


def scores(err, TT) -> dict:
    """RMS horizontal velocity error at TAUS_S [m/s] (the norm over surge and sway, RMS over starts)
    and the RMS horizontal displacement error at the horizon [m] (trapezoid of err over TT)."""
    tau = np.median(TT - TT[:, :1], axis=0)
    h = np.sqrt(np.mean(np.sum(err[:, :, :2] ** 2, -1), 0))
    out = {f"{s:g} s": float(h[min(np.searchsorted(tau, s - 1e-9), len(h) - 1)]) for s in TAUS_S}
    disp = np.sum(0.5 * (err[:, 1:, :2] + err[:, :-1, :2]) * np.diff(TT, axis=1)[:, :, None], axis=1)
    out["displacement"] = float(np.sqrt(np.mean(np.sum(disp**2, -1))))
    return out


def bridge_table(groups: dict, ests) -> list[str]:
    """Markdown rows: each estimator's bridge scores (scores) per group {name: trajectories}, the
    displacement error also as a multiple of the first estimator's (the zero predictor's)."""
    cols = [f"{s:g} s" for s in TAUS_S]
    lines = [
        "| data | estimator | starts | "
        + " | ".join(f"velocity error at {c} [m/s]" for c in cols)
        + f" | displacement error at {HORIZON_S:g} s [m] | × zero's |",
        "| --- | --- | --- | " + " | ".join("---" for _ in cols) + " | --- | --- |",
    ]
    for group, runs in groups.items():
        base = None
        for est in ests:
            err, TT = bridge_errors(est, runs)
            s = scores(err, TT)
            base = s["displacement"] if base is None else base
            lines.append(
                f"| {group} | {est.name} | {len(err)} | "
                + " | ".join(f"{s[c]:.3f}" for c in cols)
                + f" | {s['displacement']:.2f} | {s['displacement'] / base:.2f} |"
            )
    return lines + [""]


def fitted_currents(runs: list, every: int = 20) -> np.ndarray:
    """[trajectory, (median, largest)] of the current's magnitude [m/s] the model fits to the measured
    windows of each trajectory (one window every `every` pings, no outage)."""
    out = []
    for t, v, _, ctx in runs:
        c = []
        for j in range(WINDOW, len(t) + 1, every):
            g = ctx(t[j - WINDOW], t[j - 1])
            sol = fit_current_sideslip(
                v[j - WINDOW : j], t[j - WINDOW : j], np.ones(WINDOW, bool),
                g["imu"]["time_s"], g["imu"]["angular_rate_radps"], g["C_nb"],
            )  # fmt: skip
            if sol is not None:
                c.append(float(np.hypot(*sol[1][:2])))
        out.append((np.median(c), np.max(c)))
    return np.array(out)


def report(root: Path, specs, synthetic: Path | None = None) -> str:
    t0 = time.time()
    ests = [load_estimator(s) for s in ["zero", "ls:4", "current", *specs]]
    lines = []
    for lag in LAGS_S:
        runs = sea_runs(root, lag)
        lines += [f"## The attitude {lag:g} s after the DVL's stamp\n"]
        lines += bridge_table({split: [runs[k] for k in ids if k in runs] for split, ids in SPLITS.items()}, ests)
        if lag == 0.0:
            c = fitted_currents([runs[k] for k in SPLITS["train (1-7)"]])
            lines += [
                "The current the model fits to the measured windows of 1-7 (one every 20 pings): per trajectory "
                f"its median {c[:, 0].min():.2f}-{c[:, 0].max():.2f} m/s, its largest "
                f"{c[:, 1].min():.2f}-{c[:, 1].max():.2f} m/s.\n",
            ]
    if synthetic is not None:
        with open_dataset(synthetic) as ds:
            runs = truth_runs(ds)[0]
        lines += [
            f"## A generated dataset: {synthetic}\n",
            "Its own IMU samples and true attitude (navigation.rollout.ImuContext), its recorded DVL against "
            "the true body velocity.\n",
            *bridge_table({Path(synthetic).name: runs}, ests),
        ]
    args = " ".join([*(f"--estimator {s}" for s in specs), *([f"--synthetic {synthetic}"] if synthetic else [])])
    head = [
        "# The current-and-sideslip bridge on Snapir sea data\n",
        f"Made by `python -m experiments.current_sea {args} --write docs/navigation/current_sea.md` "
        f"({time.time() - t0:.0f} s): each Snapir trajectory bridged from a start every {START_EVERY_S:g} s "
        f"with {WINDOW} pings before it, each estimator fed its own output for {HORIZON_S:g} s "
        "(navigation.rollout), against the DVL velocities recorded at the later pings (their 0.02 m/s noise is a "
        "floor under every row); the body rates from the post-processed Phins attitude at 1 Hz, splined to "
        f"{IMU_HZ:g} Hz (experiments/current_sea.py). Horizontal (surge and sway) errors, RMS over the starts. "
        "`current60` has no parameter fitted to sea data; the other estimators as named (`hybrid`: the main "
        "job's, fitted to 1-7 as recorded).\n",
    ]
    return "\n".join(head + lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m experiments.current_sea", description=__doc__.split("\n")[0])
    ap.add_argument("--root", type=Path, default=DEFAULT_SEA)
    ap.add_argument("--estimator", action="append", default=[])
    ap.add_argument("--synthetic", type=Path, default=None, help="also bridge a generated dataset (with IMU)")
    ap.add_argument("--write", type=Path, default=None)
    args = ap.parse_args(argv)
    if not args.root.is_dir():
        ap.error(f"--root {args.root}: no such directory (the Snapir A-KIT folders)")
    if args.synthetic is not None and not args.synthetic.is_file():
        ap.error(f"--synthetic {args.synthetic}: no such file")
    text = report(args.root, args.estimator, args.synthetic)
    print(text)
    if args.write:
        args.write.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
