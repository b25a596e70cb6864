"""Which sea regimes do the synthetic presets cover? A kinematics check per regime.

    python -m experiments.coverage --presets snapir_calibrated snapir_coverage snapir_wide --write docs/coverage.md

Per trajectory, the four features the regime rules of experiments/regime_folds.py use (90th
percentile of |yaw rate| [deg/s], mean depth [m], std of the vertical acceleration [m/s²], DVL
lead over the labels [s]): for Snapir 1-10 as regime_folds computes them (each trajectory's own
calibrated latency), for each preset's generated set (seed 0, TRAJECTORIES x 400 s) with the
vertical acceleration from central differences at the DVL stamps, as the sea labels are made, and
the known latency. The report gives, per preset, the share of its trajectories that each regime
rule selects and the features' 5-95th percentile ranges beside each sea regime's, and the std of
the vertical acceleration by depth band (auvsim.data.statistics) for the sea and each preset.
The sea data is imported into a temporary folder and removed after the run.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from auvsim import console
from auvsim.calibration.dvl import calibrate
from auvsim.data.config import load_preset, validate_config
from auvsim.data.generate import generate
from auvsim.data.labels import central_difference_labels
from auvsim.data.reader import open_dataset
from auvsim.data.statistics import DEPTH_BINS_M, motion_statistics
from auvsim.importers.snapir import import_snapir

from .regime_folds import DEFAULT_SEA, REGIMES, features, in_regime, regimes

TRAJECTORIES = 16
FEATURES = ("yaw_rate_p90_degps", "depth_mean_m", "vdot_z_std_mps2", "dvl_lead_s")


def synthetic_features(path) -> dict:
    """{trajectory id: {feature: value}} of a generated set (module doc)."""
    out = {}
    with open_dataset(path) as ds:
        for tid in ds.trajectories():
            d = ds.load(tid, groups=("truth", "dvl"))
            tr, dv = d["truth"], d["dvl"]
            r = np.gradient(np.unwrap(tr["euler_rad"][:, 2]), tr["time_s"])
            vdot = central_difference_labels(tr, "vdot_b", dv["time_s"], tid)
            out[tid] = {
                "yaw_rate_p90_degps": float(np.degrees(np.percentile(np.abs(r), 90))),
                "depth_mean_m": float(tr["pos_ned_m"][:, 2].mean()),
                "vdot_z_std_mps2": float(np.nanstd(vdot[:, 2])),
                "dvl_lead_s": float(np.median(dv["time_s"] - dv["measured_at_s"]) * -1.0),
            }
    return out


def _range(values) -> str:
    v = np.asarray(values, float)
    return f"{np.percentile(v, 5):.3g}–{np.percentile(v, 95):.3g}" if len(v) else "–"


def _head(first: str, columns) -> list[str]:
    """A markdown table's header and rule: a first column, then `columns`."""
    return [f"| {first} | " + " | ".join(columns) + " |", "| --- |" + " --- |" * len(columns)]


def report(sea: dict, sea_regimes: dict, presets: dict, stats: dict, args, wall: float) -> str:
    lines = [
        "# Regime coverage of the synthetic presets (kinematics per regime)",
        "",
        f"Made by `python -m experiments.coverage --presets {' '.join(presets)} --trajectories {args.trajectories} "
        f"--write {args.write}` in {wall:.0f} s. Features per 400 s trajectory as the regime rules of "
        "experiments/regime_folds.py define them (the synthetic vertical acceleration from central differences "
        "at the DVL stamps, as the sea labels; the synthetic lead from its known latency). Snapir 1-10 only.",
        "",
        "## Share of trajectories each regime rule selects",
        "",
        *_head("regime", ["rule", "Snapir 1-10", *presets]),
    ]
    for name, (_, _, _, text) in REGIMES.items():
        cells = [f"{len(sea_regimes[name])} of {len(sea)}"]
        cells += [f"{sum(in_regime(f, name) for f in feats.values())} of {len(feats)}" for feats in presets.values()]
        lines.append(f"| {name} | {text} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Feature ranges (5th-95th percentile over trajectories)",
        "",
        *_head("set", FEATURES),
    ]
    for name, members in sea_regimes.items():
        rows = [sea[f"snapir{k:02d}"] for k in members]
        lines.append(
            f"| Snapir, {name} ({', '.join(map(str, members))}) | "
            + " | ".join(_range([r[k] for r in rows]) for k in FEATURES)
            + " |"
        )
    lines.append("| Snapir 1-10 | " + " | ".join(_range([r[k] for r in sea.values()]) for k in FEATURES) + " |")
    for p, feats in presets.items():
        lines.append(f"| {p} | " + " | ".join(_range([r[k] for r in feats.values()]) for k in FEATURES) + " |")
    bands = [f"{lo:g}-{hi:g} m" for lo, hi in DEPTH_BINS_M]
    lines += [
        "",
        "## Std of the vertical acceleration by depth [m/s²] (auvsim.data.statistics, DVL stamps)",
        "",
        *_head("set", bands),
    ]
    for name, s in stats.items():
        lines.append(f"| {name} | " + " | ".join(f"{s['vdot_b_z_std_by_depth'][b]:.3f}" for b in bands) + " |")
    lines += ["", "nan: fewer than 20 pings in that band.", ""]
    return "\n".join(lines)


def run(args) -> int:
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="auvsim-coverage-") as tmp:
        tmp = Path(tmp)
        sea_path = tmp / "snapir.h5"
        import_snapir(args.sea, sea_path, train="1-10", test="")
        cal = calibrate(sea_path, tmp / "cal", command="coverage: every trajectory on its own")
        sea = features(sea_path, cal)
        stats = {"Snapir 1-10": motion_statistics(sea_path, "stored")}
        presets = {}
        for name in args.presets:
            cfg = load_preset(name)
            cfg["dataset"].update(trajectories=args.trajectories, duration_s=400.0, seed=0)
            validate_config(cfg)
            path = tmp / f"{name}.h5"
            generate(cfg, path, workers=args.workers, overwrite=True, progress=False)
            presets[name] = synthetic_features(path)
            stats[name] = motion_statistics(path, "central_difference")
    text = report(sea, regimes(sea), presets, stats, args, time.perf_counter() - t0)
    if args.write:
        Path(args.write).write_text(text)
    print(text)
    return 0


def main(argv=None) -> int:
    ap = console.parser(prog="python -m experiments.coverage", description=__doc__.splitlines()[0])
    ap.add_argument("--presets", nargs="+", default=["snapir_calibrated", "snapir_coverage", "snapir_wide"])
    ap.add_argument("--trajectories", type=int, default=TRAJECTORIES, help="400 s trajectories per preset")
    ap.add_argument("--sea", default=str(DEFAULT_SEA), help="Snapir A-KIT folder")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--write", help="markdown file to write (e.g. docs/coverage.md)")
    args = ap.parse_args(argv)
    try:
        return run(args)
    except (ValueError, FileNotFoundError, OSError) as exc:
        return console.error("coverage", exc)


if __name__ == "__main__":
    sys.exit(main())
