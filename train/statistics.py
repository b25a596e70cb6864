"""Motion statistics of a dataset: speed, acceleration and turn-rate distributions.

    python -m train.statistics data/paper.h5 data/snapir.h5

Used to check that the synthetic preset covers the sea data's motion. Per
dataset, over all trajectories, at the DVL stamps: surge speed (m/s), the two
acceleration labels per axis (m/s², body FRD) and the yaw rate (deg/s, from
the truth Euler angles), each as mean, std and 5/50/95th percentiles.
"""
from __future__ import annotations

import json
import sys

import numpy as np

from auvsim.dataset import open_dataset


def motion_statistics(path) -> dict:
    sp, vd, ai, yr, dep = [], [], [], [], []
    with open_dataset(path) as ds:
        for tid in ds.trajectories():
            d = ds.load(tid, groups=("truth", "dvl"))
            tr, dv = d["truth"], d["dvl"]
            t = tr["time_s"]
            yaw_rate = np.rad2deg(np.gradient(np.unwrap(tr["euler_rad"][:, 2]), t))
            yr.append(np.interp(dv["time_s"], t, yaw_rate))
            sp.append(dv["v_b_mps"][:, 0])
            vd.append(dv["vdot_b_mps2"])
            ai.append(dv["a_inertial_b_mps2"])
            dep.append(np.interp(dv["time_s"], t, tr["pos_ned_m"][:, 2]))
    def summ(x):
        x = np.asarray(x)
        return {"mean": float(np.mean(x)), "std": float(np.std(x)),
                "p5": float(np.percentile(x, 5)), "p50": float(np.percentile(x, 50)), "p95": float(np.percentile(x, 95))}
    vd, ai = np.concatenate(vd), np.concatenate(ai)
    out = {"surge_mps": summ(np.concatenate(sp)), "depth_m": summ(np.concatenate(dep)),
           "yaw_rate_degps_abs": summ(np.abs(np.concatenate(yr)))}
    for i, a in enumerate("xyz"):
        out[f"vdot_b_{a}"] = summ(vd[:, i])
        out[f"a_inertial_b_{a}"] = summ(ai[:, i])
    return out


def compare(paths) -> str:
    stats = {str(p): motion_statistics(p) for p in paths}
    keys = list(next(iter(stats.values())))
    lines = [f"{'quantity':<22}" + "".join(f"{p[-28:]:>30}" for p in stats)]
    for k in keys:
        lines.append(f"{k:<22}" + "".join(
            f"{s[k]['mean']:>9.3f} ±{s[k]['std']:>6.3f} [{s[k]['p5']:>6.2f},{s[k]['p95']:>6.2f}]" for s in stats.values()))
    return "\n".join(lines)


if __name__ == "__main__":
    print(compare(sys.argv[1:]))
