"""`auvsim navigate`: the INS/DVL/depth EKF over every trajectory of a dataset with IMU data.

    auvsim navigate --data X.h5 --out DIR [--estimator SPEC ...] [--trajectories 000000 000003]
        [--outage START END] [--initial-error DV_MPS DTHETA_DEG] [--heading-sigma-deg S] [--accel-lag S]

Per trajectory: INS/DVL (mode dvl_aided; with --outage, ins_only through it), and with each
--estimator (auvsim.estimation.interface specs: ls:N, zero, a checkpoint, module:callable) the
accel update (the estimator's vdot_b at every ping as a measurement) or, with --outage, the
bridge and the accel update through it. The filter is tuned to the dataset's sensor classes
(navigation.tuning.nav_config) and started on the truth, or --initial-error off it (velocity in
m/s along each NED axis, heading in deg). --heading-sigma-deg: a heading reference of that σ
at 1 Hz simulated from the truth (navigation.aiding; seeded by the trajectory id). --accel-lag:
how long before its newest DVL sample each estimator's vdot_b holds [s] (ls:N at 1 Hz: (N − 1)/2,
its window's centre; navigation.timing), where the accel update in normal operation then applies
it (default: at the ping). Scored
against the file's truth: DIR/results.json
(one record per trajectory, mode and estimator: horizontal position error at the end [m] and in
% of the distance travelled, position and velocity RMSE, the position-velocity NEES at the end)
and a table on stdout.
"""

from __future__ import annotations

import sys
import zlib
from pathlib import Path

import numpy as np

from auvsim import console, jsonio
from auvsim.data.reader import DatasetError, open_dataset
from auvsim.estimation.interface import EstimatorError, check_label, load_estimator
from auvsim.navigation.aiding import heading_reference
from auvsim.navigation.filter import NavigationError, run_filter
from auvsim.navigation.scoring import score_run
from auvsim.navigation.tuning import nav_config

LOG = console.logger("navigate")


def navigate(
    data,
    out,
    estimators=(),
    trajectories=None,
    outage=None,
    initial_error=None,
    heading_sigma_deg=None,
    accel_lag_s=None,
) -> list[dict]:
    """Run the filter over the dataset (module doc); returns the records, also written to OUT/results.json."""
    if heading_sigma_deg is not None and not heading_sigma_deg > 0:
        raise NavigationError(f"--heading-sigma-deg: must be > 0, got {heading_sigma_deg:g}")
    if accel_lag_s is not None and not (np.isfinite(accel_lag_s) and 0 <= accel_lag_s <= 60):
        raise NavigationError(f"--accel-lag: must be between 0 and 60 s, got {accel_lag_s:g}")
    ests = {}
    for spec in estimators:
        est = load_estimator(spec)
        check_label(est, str(spec), "vdot_b")
        ests[getattr(est, "name", str(spec))] = est
    err0 = None
    if initial_error is not None:
        dv, dpsi = initial_error
        err0 = (np.full(3, float(dv)), np.deg2rad([0.0, 0.0, float(dpsi)]))
    rows = []
    with open_dataset(data) as ds:
        nc = nav_config(ds.settings) if ds.settings else None
        if nc is None:
            raise NavigationError(
                f"{data}: no generation config to tune the filter from (a synthetic dataset is needed)"
            )
        tids = list(trajectories) if trajectories else ds.trajectories()
        unknown = sorted(set(tids) - set(ds.trajectories()))
        if unknown:
            raise NavigationError(f"{data}: no trajectories {unknown} (it has {len(ds.trajectories())})")
        with console.progress(total=len(tids), desc="navigate", unit="trajectories") as bar:
            for tid in tids:
                traj = ds.load(tid)
                if "imu" not in traj:
                    raise NavigationError(f"{data}: trajectory {tid} has no imu group (navigation needs IMU data)")
                tr = traj["truth"]
                heading = None
                if heading_sigma_deg is not None:
                    rng = np.random.default_rng(zlib.crc32(tid.encode()))
                    heading = heading_reference(tr, np.deg2rad(heading_sigma_deg), 1.0, rng)
                t_end = float(traj["imu"]["time_s"][-1])
                a, b = (float(outage[0]), float(outage[1])) if outage else (float(traj["imu"]["time_s"][0]), t_end)
                plain = "ins_only" if outage else "dvl_aided"
                runs = [(plain, "none", None)]
                modes = ("bridge", "accel_update") if outage else ("accel_update",)
                runs += [(m, n, e) for n, e in ests.items() for m in modes]
                for mode, name, est in runs:
                    win = int(getattr(est, "window", None) or 4)
                    r = run_filter(
                        traj,
                        nc,
                        outage=(a, b) if outage else None,
                        mode=mode,
                        estimator=None if est is None else est.predict,
                        window=win,
                        initial_error=err0,
                        heading=heading,
                        accel_lag_s=None if est is None else accel_lag_s,
                    )
                    m = score_run(r, tr, a, b)
                    keep = ("pos_error_end_m", "pos_error_pct_dt", "pos_rmse_m", "vel_rmse_mps", "nees_end", "rejected")
                    rows.append({"trajectory": tid, "nav_mode": mode, "estimator": name} | {k: m[k] for k in keep})
                bar.update()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    args = {"data": str(data), "estimators": list(estimators), "outage": outage, "initial_error": initial_error}
    args["heading_sigma_deg"], args["accel_lag_s"] = heading_sigma_deg, accel_lag_s
    (out / "results.json").write_text(jsonio.dumps({"args": args, "rows": rows}, indent=2))
    return rows


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim navigate", description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="a dataset with imu, dvl and truth groups (auvsim generate)")
    ap.add_argument("--out", required=True, help="output folder (results.json)")
    ap.add_argument(
        "--estimator", action="append", default=[], help="estimator spec (ls:N, zero, current:N, CKPT.pt, mod:fn)"
    )
    ap.add_argument("--trajectories", nargs="+", help="trajectory ids (default: all)")
    ap.add_argument("--outage", nargs=2, type=float, metavar=("START_S", "END_S"), help="a DVL outage [s]")
    ap.add_argument(
        "--initial-error",
        nargs=2,
        type=float,
        metavar=("DV_MPS", "DPSI_DEG"),
        help="start the filter off the truth: velocity error per NED axis [m/s], heading error [deg]",
    )
    ap.add_argument(
        "--heading-sigma-deg", type=float, help="a heading reference of this σ [deg] at 1 Hz (default: none)"
    )
    ap.add_argument(
        "--accel-lag",
        type=float,
        metavar="S",
        help="each estimate holds S seconds before its newest DVL sample (ls:N at 1 Hz: (N-1)/2; default: at the ping)",
    )
    args = ap.parse_args(argv)
    try:
        rows = navigate(
            args.data,
            args.out,
            args.estimator,
            args.trajectories,
            args.outage,
            args.initial_error,
            args.heading_sigma_deg,
            args.accel_lag,
        )
    except (NavigationError, DatasetError, EstimatorError, FileNotFoundError, ValueError) as exc:
        return console.error("auvsim navigate", exc)
    print("| trajectory | mode / estimator | end error [m] | % of distance | position RMSE [m] | velocity RMSE [m/s] |")
    print("| --- | --- | --- | --- | --- | --- |")
    for r in rows:
        pct = "-" if r["pos_error_pct_dt"] is None else f"{r['pos_error_pct_dt']:.2f}"
        print(
            f"| {r['trajectory']} | {r['nav_mode']} / {r['estimator']} | {r['pos_error_end_m']:.3f} | {pct} | "
            f"{r['pos_rmse_m']:.3f} | {r['vel_rmse_mps']:.4f} |"
        )
    print(f"wrote {Path(args.out) / 'results.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
