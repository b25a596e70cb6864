"""Navigation figures of merit (not a test): what tests/navigation/test_navigation.py asserts, printed.

    python benchmarks/navigation_checks.py

1. Strapdown mechanisation with a perfect IMU against the simulated truth (quick preset,
   ideal IMU and DVL, 2 trajectories x 100 s), from the 100 Hz samples and from the IMU's
   increments: maximum position [mm], velocity [m/s] and attitude [µrad] error, and the median
   error of each interval's rotation [rad].
2. Filter consistency: NEES of position and velocity (3x3 blocks of P) averaged over 12
   Monte Carlo trajectories (quick preset, seed 3) at t = 20, 50, 80, 99 s, with the 95 % χ² bounds.
Both use the same datasets and code as the tests.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from auvsim import frames
from auvsim.data import generate as datagen
from auvsim.data.config import load_preset
from auvsim.data.reader import open_dataset
from auvsim.navigation.filter import mechanise, run_filter
from auvsim.navigation.tuning import nav_config


def generate(path, n, duration, seed=0, ideal=False):
    cfg = load_preset("quick")
    cfg["dataset"].update(trajectories=n, duration_s=duration, batch_size=n, seed=seed)
    if ideal:
        cfg["imu"], cfg["dvl"] = {"ideal": True, "increments": True}, {"ideal": True}
    datagen.generate(cfg, path, progress=False)
    return path


def main() -> int:
    with tempfile.TemporaryDirectory() as d:
        with open_dataset(generate(Path(d) / "ideal.h5", 2, 100.0, ideal=True)) as ds:
            for tid in ds.trajectories():
                tr, imu = ds.load(tid)["truth"], ds.load(tid)["imu"]
                C0 = frames.quat_to_rotmat(tr["q_nb"][0])
                v_ned = frames.apply(frames.quat_to_rotmat(tr["q_nb"]), tr["v_b_mps"])
                p0, v0 = tr["pos_ned_m"][0], C0 @ tr["v_b_mps"][0]
                f, w = imu["specific_force_mps2"], imu["angular_rate_radps"]
                truth_rot = Rotation.from_quat(tr["q_nb"][:, [1, 2, 3, 0]])  # scipy: [x, y, z, w]
                for what, kw in (
                    ("samples", {}),
                    ("increments", {"dtheta": imu["delta_angle_rad"], "dv": imu["delta_velocity_mps"]}),
                ):
                    P, V, Cs = mechanise(imu["time_s"], f, w, p0, v0, C0, gravity=9.81, **kw)
                    # attitude error and, per IMU interval, the error of the interval's rotation [rad]
                    err = (truth_rot.inv() * Rotation.from_matrix(Cs)).magnitude()
                    mech_rot = Rotation.from_matrix(Cs)
                    step = (
                        (truth_rot[:-1].inv() * truth_rot[1:]).inv() * (mech_rot[:-1].inv() * mech_rot[1:])
                    ).magnitude()
                    print(
                        f"mechanisation, perfect IMU {what}, trajectory {tid}, 100 s: max position error "
                        f"{np.abs(P - tr['pos_ned_m']).max() * 1e3:.4f} mm, velocity {np.abs(V - v_ned).max():.2e} m/s, "
                        f"attitude {err.max() * 1e6:.3f} µrad, per-interval rotation error median {np.median(step):.1e} rad"
                    )
        nees_p, nees_v = [], []
        with open_dataset(generate(Path(d) / "mc.h5", 12, 100.0, seed=3)) as ds:
            nc = nav_config(ds.settings)
            for tid in ds.trajectories():
                data = ds.load(tid)
                tr = data["truth"]
                r = run_filter(data, nc)
                ks = np.searchsorted(r["time_s"], [20.0, 50.0, 80.0, 99.0])
                v_ned = frames.apply(frames.quat_to_rotmat(tr["q_nb"]), tr["v_b_mps"])
                ep, ev = r["pos_ned_m"][ks] - tr["pos_ned_m"][ks], r["vel_ned_mps"][ks] - v_ned[ks]
                B = r["P_pos_vel"][ks]
                nees_p.append(np.einsum("ka,kab,kb->k", ep, np.linalg.inv(B[:, :3, :3]), ep))
                nees_v.append(np.einsum("ka,kab,kb->k", ev, np.linalg.inv(B[:, 3:, 3:]), ev))
    M = len(nees_p)
    print(
        f"NEES over {M} runs at t = 20, 50, 80, 99 s; 95 % bounds [{chi2.ppf(0.025, 3 * M) / M:.2f}, "
        f"{chi2.ppf(0.975, 3 * M) / M:.2f}]"
    )
    print("  position", np.round(np.mean(nees_p, axis=0), 2), " velocity", np.round(np.mean(nees_v, axis=0), 2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
