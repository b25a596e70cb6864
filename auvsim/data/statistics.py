"""Motion statistics of a dataset: speed, acceleration and turn-rate distributions.

    python -m auvsim.data.statistics data/paper.h5 data/snapir.h5 [--label-source central_difference]

Used to check that the synthetic preset covers the sea data's motion. Per
dataset, over all trajectories, at the DVL stamps: surge speed (m/s), the two
acceleration labels per axis (m/s², body FRD) and the yaw rate (deg/s, from
the truth Euler angles), each as mean, std and 5/50/95th percentiles; and where the acceleration's
power lies: the fraction of its Welch spectrum (d/dt of body velocity, per
axis, averaged over trajectories) in bands of period; the standard deviation of
the heave acceleration in bins of depth; the DVL vertical velocity (m/s, body
FRD, bottom-locked pings).
"""

from __future__ import annotations

import sys

import numpy as np
from scipy.signal import welch

from auvsim import console
from auvsim.data.labels import DEFAULT_LABEL_SOURCE, LABEL_SOURCES, central_difference_labels
from auvsim.data.reader import DatasetError, open_dataset

PERIOD_BANDS_S = ((60.0, np.inf), (20.0, 60.0), (8.0, 20.0), (4.0, 8.0), (2.0, 4.0))
DEPTH_BINS_M = ((0.0, 8.0), (8.0, 14.0), (14.0, 20.0), (20.0, np.inf))


def band_power_fractions(series, rate_hz: float, bands=PERIOD_BANDS_S, nperseg: int = 128) -> np.ndarray:
    """Fraction of the Welch power of each column in each band of period (s).

    series: list of [T_k, A] arrays sampled at rate_hz (for example accelerations in
    m/s², body FRD, one array per trajectory); NaN samples are filled by linear
    interpolation; arrays shorter than nperseg samples are skipped. Returns
    [len(bands), A]; the spectra of the arrays are averaged."""
    total = 0.0
    for x in series:
        x = np.array(x, dtype=float)
        for j in range(x.shape[1]):
            bad = ~np.isfinite(x[:, j])
            if bad.all():
                raise ValueError("a series is NaN throughout")
            if bad.any():
                idx = np.arange(len(x))
                x[bad, j] = np.interp(idx[bad], idx[~bad], x[~bad, j])
        if len(x) < nperseg:
            continue
        f, p = welch(x - x.mean(0), fs=rate_hz, nperseg=nperseg, axis=0)
        total = total + p
    if np.isscalar(total):
        raise ValueError(f"no series of at least {nperseg} samples for a spectrum")
    with np.errstate(divide="ignore"):
        period = 1.0 / f
    frac = np.array([total[(period >= lo) & (period < hi)].sum(0) for lo, hi in bands])
    return frac / total[f > 0].sum(0)


def motion_statistics(path, label_source: str = DEFAULT_LABEL_SOURCE) -> dict:
    """Statistics of one dataset (see module doc); label_source "central_difference" recomputes the
    acceleration labels as auvsim.data.labels.central_difference_labels does."""
    sp, vd, ai, yr, dep, rates, vz = [], [], [], [], [], [], []
    with open_dataset(path) as ds:
        for tid in ds.trajectories():
            d = ds.load(tid, groups=("truth", "dvl"))
            tr, dv = d["truth"], d["dvl"]
            t = tr["time_s"]
            yaw_rate = np.rad2deg(np.gradient(np.unwrap(tr["euler_rad"][:, 2]), t))
            yr.append(np.interp(dv["time_s"], t, yaw_rate))
            sp.append(dv["v_b_mps"][:, 0])
            vz.append(np.where(dv["bottom_lock"].astype(bool), dv["velocity_body_mps"][:, 2], np.nan))
            if label_source == "stored":
                vd.append(dv["vdot_b_mps2"])
                ai.append(dv["a_inertial_b_mps2"])
            else:
                vd.append(central_difference_labels(tr, "vdot_b", dv["time_s"], tid))
                ai.append(central_difference_labels(tr, "a_inertial_b", dv["time_s"], tid))
            dep.append(np.interp(dv["time_s"], t, tr["pos_ned_m"][:, 2]))
            rates.append(1.0 / np.median(np.diff(dv["time_s"])))

    def summ(x):
        x = np.asarray(x)
        return {
            "mean": float(np.mean(x)),
            "std": float(np.std(x)),
            "p5": float(np.percentile(x, 5)),
            "p50": float(np.percentile(x, 50)),
            "p95": float(np.percentile(x, 95)),
        }

    try:
        bands = band_power_fractions(vd, float(np.median(rates)))
    except ValueError:  # trajectories too short for a spectrum
        bands = None
    vd, ai, dep, vz = np.concatenate(vd), np.concatenate(ai), np.concatenate(dep), np.concatenate(vz)
    out = {
        "surge_mps": summ(np.concatenate(sp)),
        "depth_m": summ(dep),
        "yaw_rate_degps_abs": summ(np.abs(np.concatenate(yr))),
        "dvl_velocity_z_mps": summ(vz[np.isfinite(vz)]),
    }
    for i, a in enumerate("xyz"):
        out[f"vdot_b_{a}"] = summ(vd[:, i])
        out[f"a_inertial_b_{a}"] = summ(ai[:, i])
    out["vdot_b_z_std_by_depth"] = {}
    for lo, hi in DEPTH_BINS_M:
        sel = (dep >= lo) & (dep < hi) & np.isfinite(vd[:, 2])
        out["vdot_b_z_std_by_depth"][f"{lo:g}-{hi:g} m"] = (
            float(np.std(vd[sel, 2])) if sel.sum() >= 20 else float("nan")
        )
    if bands is not None:
        out["vdot_b_power_fraction"] = {
            f"{lo:g}-{hi:g} s": frac.tolist() for (lo, hi), frac in zip(PERIOD_BANDS_S, bands)
        }
    return out


def compare(paths, label_source: str = DEFAULT_LABEL_SOURCE) -> str:
    stats = {str(p): motion_statistics(p, label_source) for p in paths}
    keys = [k for k in next(iter(stats.values())) if k not in ("vdot_b_power_fraction", "vdot_b_z_std_by_depth")]
    lines = [f"{'quantity':<22}" + "".join(f"{p[-28:]:>30}" for p in stats)]
    for k in keys:
        lines.append(
            f"{k:<22}"
            + "".join(
                f"{s[k]['mean']:>9.3f} ±{s[k]['std']:>6.3f} [{s[k]['p5']:>6.2f},{s[k]['p95']:>6.2f}]"
                for s in stats.values()
            )
        )
    lines.append("std of vdot_b z (m/s^2) by depth:")
    for band in next(iter(stats.values()))["vdot_b_z_std_by_depth"]:
        lines.append(f"  {band:<20}" + "".join(f"{s['vdot_b_z_std_by_depth'][band]:>30.3f}" for s in stats.values()))
    if not all("vdot_b_power_fraction" in s for s in stats.values()):
        return "\n".join(lines + ["(trajectories too short for acceleration spectra)"])
    lines.append("fraction of vdot_b power (x / y / z) by period band:")
    for band in next(iter(stats.values()))["vdot_b_power_fraction"]:
        lines.append(
            f"  {band:<20}"
            + "".join(f"{' / '.join(f'{v:.2f}' for v in s['vdot_b_power_fraction'][band]):>30}" for s in stats.values())
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim statistics", description=__doc__.splitlines()[0])
    ap.add_argument("datasets", nargs="+", metavar="DATASET.h5")
    ap.add_argument(
        "--label-source",
        default=DEFAULT_LABEL_SOURCE,
        choices=LABEL_SOURCES,
        help="acceleration labels as stored, or recomputed by central differences like the sea labels",
    )
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        print(compare(args.datasets, args.label_source))
    except (DatasetError, FileNotFoundError, KeyError, ValueError) as exc:
        return console.error("statistics", exc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
