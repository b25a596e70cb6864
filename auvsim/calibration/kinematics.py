"""Manoeuvring kinematics of a dataset, and the fit of vehicle coefficients to them.

The sea recordings have no control inputs, but their kinematics constrain the
vehicle: how hard it turns (yaw-rate distribution), how much it sideslips per
unit yaw rate (the sway/yaw derivative balance), and how large its body
accelerations are. `kinematics(path, ids)` measures these on any dataset
(imported sea data or generated) the same way: everything at the DVL stamps
(1 Hz at sea), yaw rate by central differences of the unwrapped truth yaw, the
acceleration labels by central differences as the sea labels are
(auvsim.data.labels.central_difference_labels). Units: deg/s, m/s, m/s², body FRD.

    python -m auvsim.calibration.kinematics measure --data data/snapir.h5 --trajectories 1-7
    python -m auvsim.calibration.kinematics fit --sea data/snapir.h5 --trajectories 1-7 --out docs/snapir_fit
"""

from __future__ import annotations

import json
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

from auvsim import console, frames, jsonio
from auvsim.data.labels import differentiated_labels
from auvsim.data.reader import open_dataset
from auvsim.vehicles.loader import resolve_vehicle_path

TURN_MIN_DEGPS = 2.0  # samples turning faster than this enter the sideslip slope


def _at(t, x, t_q):
    return np.stack([np.interp(t_q, t, x[:, k]) for k in range(x.shape[1])], 1)


def trajectory_kinematics(ds, tid: str) -> dict:
    """Per-ping arrays of one trajectory: yaw rate r (deg/s), sway v and surge u (m/s, truth,
    body FRD, over ground), vdot_b (m/s², central differences at the DVL stamps), depth (m, NED z)."""
    d = ds.load(tid, groups=("truth", "dvl"))
    tr, dv = d["truth"], d["dvl"]
    t = dv["time_s"]
    tt = tr["time_s"]
    # truth sampled at the DVL stamps (the sea truth is at the stamps already)
    idx = np.clip(np.searchsorted(tt, t), 0, len(tt) - 1)
    exact = np.abs(tt[idx] - t) < 1e-6
    if exact.all():
        q = tr["q_nb"][idx]
        v_b = tr["v_b_mps"][idx]
        yaw = np.unwrap(tr["euler_rad"][idx, 2])
        depth = tr["pos_ned_m"][idx, 2]
    else:
        q = _at(tt, tr["q_nb"], t)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        v_b = _at(tt, tr["v_b_mps"], t)
        yaw = np.interp(t, tt, np.unwrap(tr["euler_rad"][:, 2]))
        depth = np.interp(t, tt, tr["pos_ned_m"][:, 2])
    r = np.rad2deg(np.gradient(yaw, t))
    C = frames.quat_to_rotmat(q)
    vdot_b, _ = differentiated_labels(t, C, frames.apply(C, v_b))
    return {"r_degps": r, "u_mps": v_b[:, 0], "v_mps": v_b[:, 1], "vdot_b": vdot_b, "depth_m": depth}


#: depth bands [m] of the heave-acceleration std (wave motion falls off with depth)
DEPTH_BANDS_M = ((0.0, 8.0), (8.0, 14.0), (14.0, 20.0), (20.0, 1e4))


def kinematics(path, ids=None) -> dict:
    """Summary of the manoeuvring kinematics over the trajectories `ids` (all when None):
    vdot_b std per axis (m/s²), |yaw rate| percentiles 50/90/99 (deg/s), and the slope of
    sway velocity against yaw rate (m/s per rad/s, i.e. metres; least squares with an offset,
    over samples turning faster than TURN_MIN_DEGPS), and per DEPTH_BANDS_M band the fraction of
    samples and their heave-acceleration std (m/s², None for an empty band)."""
    with open_dataset(path) as ds:
        if ids is None or isinstance(ids, str):  # None: all; "1-7": by trailing number
            from auvsim.calibration.dvl import select_ids

            ids = select_ids(ds.trajectories(), ids)
        ids = list(ids)
        parts = [trajectory_kinematics(ds, tid) for tid in ids]
    r = np.concatenate([p["r_degps"] for p in parts])
    v = np.concatenate([p["v_mps"] for p in parts])
    a = np.concatenate([p["vdot_b"] for p in parts])
    z = np.concatenate([p["depth_m"] for p in parts])
    ok = np.isfinite(r) & np.isfinite(v)
    turn = ok & (np.abs(r) > TURN_MIN_DEGPS)
    if turn.sum() < 10:
        raise ValueError(
            f"{path}: fewer than 10 samples turn faster than {TURN_MIN_DEGPS} deg/s; the sideslip slope is undetermined"
        )
    A = np.stack([np.deg2rad(r[turn]), np.ones(turn.sum())], 1)
    coef, *_ = np.linalg.lstsq(A, v[turn], rcond=None)
    fin = np.isfinite(a).all(1)
    bands = []
    for lo, hi in DEPTH_BANDS_M:
        m = fin & (z >= lo) & (z < hi)
        bands.append([lo, hi, float(m.mean()), float(np.std(a[m, 2])) if m.sum() > 1 else None])
    a = a[fin]
    ra = np.abs(r[ok])
    return {
        "trajectories": ids,
        "samples": int(ok.sum()),
        "vdot_b_std": np.std(a, 0).tolist(),
        "yaw_rate_abs_p50_p90_p99": np.percentile(ra, [50, 90, 99]).tolist(),
        "sideslip_slope_m": float(coef[0]),
        "turn_samples": int(turn.sum()),
        "heave_std_by_depth": bands,
    }


# ---------------------------------------------------------------------------
# fitting vehicle coefficients by simulation


def set_numeric(xml: str, name: str, values) -> str:
    """The vehicle file text with <numeric name=NAME data=...> replaced by `values`."""
    data = " ".join(f"{float(x):.6g}" for x in np.atleast_1d(values))
    new, n = re.subn(rf'(<numeric name="{name}" data=")[^"]*(")', rf"\g<1>{data}\g<2>", xml)
    if n != 1:
        raise ValueError(f"vehicle file has {n} fields named {name!r}, expected one")
    return new


def get_numeric(xml: str, name: str) -> np.ndarray:
    m = re.search(rf'<numeric name="{name}" data="([^"]*)"', xml)
    if m is None:
        raise ValueError(f"vehicle file has no field {name!r}")
    return np.array(m.group(1).split(), float)


def simulate_kinematics(
    xml: str,
    preset: str = "paper",
    trajectories: int = 20,
    seed: int = 0,
    workdir: str | Path | None = None,
    extra_set=(),
) -> dict:
    """Generate `trajectories` missions of `preset` with the vehicle file text `xml` (same seed,
    hence the same missions, for every candidate) and measure their kinematics."""
    from auvsim.data.config import apply_override, load_preset
    from auvsim.data.generate import generate

    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        veh = Path(tmp) / "candidate.xml"
        veh.write_text(xml)
        cfg = load_preset(preset)
        cfg["dataset"].update(trajectories=trajectories, seed=seed, vehicle=str(veh))
        for s in extra_set:
            apply_override(cfg, s)
        generate(cfg, Path(tmp) / "sim.h5", workers=2, progress=False)
        return kinematics(Path(tmp) / "sim.h5")


#: the kinematic quantities the hull and rudder coefficients pin down, and how each is read
#: from a kinematics() summary; the fit minimises the sum of squared relative errors
TARGETS = {
    "vdot_b_x_std": lambda k: k["vdot_b_std"][0],
    "vdot_b_y_std": lambda k: k["vdot_b_std"][1],
    "yaw_rate_abs_p90": lambda k: k["yaw_rate_abs_p50_p90_p99"][1],
    "yaw_rate_abs_p99": lambda k: k["yaw_rate_abs_p50_p90_p99"][2],
    "sideslip_slope_m": lambda k: k["sideslip_slope_m"],
}
#: reported beside the targets, not fitted (set by the preset's waves and arcs, not the hull)
REPORTED = {
    "vdot_b_z_std": lambda k: k["vdot_b_std"][2],
    "yaw_rate_abs_p50": lambda k: k["yaw_rate_abs_p50_p90_p99"][0],
}

#: the fitted fields and their grids: sway lift factor, rudder area scale (on the file's area
#: or --rudder0), fin rate limit [deg/s], fin drag coefficient [1/rad²]
GRID = {
    "hydro_hull_sway_lift": (1.5, 2.0),
    "rudder_area_scale": (0.9, 1.0, 1.15),
    "hydro_fin_rate_max_degps": (5.0, 10.0),
    "hydro_fin_drag_cd": (0.5, 1.0, 1.5),
}
#: the fitted fields that are optional in a vehicle file (inserted when absent)
_OPTIONAL = ("hydro_hull_sway_lift", "hydro_fin_rate_max_degps", "hydro_fin_drag_cd")


def candidate_xml(base: str, params: dict, rudder0) -> str:
    """The base vehicle file with the fitted fields set (optional fields inserted if absent)."""
    xml = base
    for name in (n for n in _OPTIONAL if n in params):
        if f'name="{name}"' in xml:
            xml = set_numeric(xml, name, params[name])
        else:
            xml = xml.replace(
                '<numeric name="hydro_fin_max_deg"',
                f'<numeric name="{name}" data="{params[name]:g}"/>\n    <numeric name="hydro_fin_max_deg"',
                1,
            )
    r = np.asarray(rudder0, float)
    return set_numeric(xml, "hydro_rudder", [r[0] * params["rudder_area_scale"], r[1], r[2]])


def cost(sim: dict, sea: dict) -> float:
    return float(sum(((f(sim) - f(sea)) / f(sea)) ** 2 for f in TARGETS.values()))


def fit(sea_path, train_ids, test_ids, vehicle="snapir_a18d", base_rudder=None, trajectories=20, grid=None) -> dict:
    """Grid search over `grid` (default GRID) on the sea trajectories `train_ids`; `test_ids` are
    only measured."""
    import itertools

    grid = GRID if grid is None else grid
    base = resolve_vehicle_path(vehicle).read_text()
    rudder0 = get_numeric(base, "hydro_rudder") if base_rudder is None else base_rudder
    sea_tr, sea_te = kinematics(sea_path, train_ids), kinematics(sea_path, test_ids)
    rows = []
    for values in itertools.product(*grid.values()):
        params = dict(zip(grid, values))
        sim = simulate_kinematics(candidate_xml(base, params, rudder0), trajectories=trajectories)
        rows.append({"params": params, "cost": cost(sim, sea_tr), "sim": sim})
        print(json.dumps({**params, "cost": round(rows[-1]["cost"], 4)}), flush=True)
    best = min(rows, key=lambda r: r["cost"])
    return {
        "sea_train": sea_tr,
        "sea_test": sea_te,
        "rows": rows,
        "best": best,
        "rudder0": np.asarray(rudder0).tolist(),
    }


def _relative(value: float, reference: float) -> float:
    """(value − reference) / reference, NaN for a zero reference."""
    return (value - reference) / reference if reference != 0 else float("nan")


def _comparison_rows(train: dict, syn: dict, test: dict, fitted_column: bool) -> list[str]:
    """Markdown rows, one per quantity of TARGETS and REPORTED: sea train, synthetic, its relative
    error, sea test, its relative error (and, with fitted_column, whether the fit used it)."""
    rows = []
    for name, f in {**TARGETS, **REPORTED}.items():
        a, m, t = f(train), f(syn), f(test)
        fitted = f" {'yes' if name in TARGETS else 'no'} |" if fitted_column else ""
        rows.append(
            f"| {name} |{fitted} {a:.4g} | {m:.4g} | {100 * _relative(m, a):+.0f} % "
            f"| {t:.4g} | {100 * _relative(m, t):+.0f} % |"
        )
    return rows


def report(result: dict, command: str) -> str:
    b = result["best"]
    lines = [
        "# Snapir hull and rudder fitted to the sea kinematics",
        "",
        f"Made by `{command}` (Snapir trajectories 1–7 fitted, 8–10 only checked; synthetic: the "
        "`paper` preset, 20 trajectories, seed 0, the same missions for every candidate).",
        "",
        "Fitted: "
        + ", ".join(f"`{k}` = {v:g}" for k, v in b["params"].items())
        + f" (rudder area {result['rudder0'][0] * b['params']['rudder_area_scale']:.4g} m²); "
        f"cost (sum of squared relative errors on the fitted quantities) {b['cost']:.4f}.",
        "",
        "| quantity | fitted? | sea 1–7 | synthetic (fitted model) | error vs 1–7 | sea 8–10 | error vs 8–10 |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    lines += _comparison_rows(result["sea_train"], b["sim"], result["sea_test"], fitted_column=True)
    lines += [
        "",
        "Units: m/s² (vdot_b std, central differences at 1 Hz), deg/s (|yaw rate| percentiles), "
        "metres (slope of sway velocity against yaw rate, samples turning faster than "
        f"{TURN_MIN_DEGPS:g} deg/s).",
        "",
        "Heave acceleration by depth band (wave motion; set by the preset's sea state, not fitted): "
        "share of samples and std [m/s²]:",
        "",
        "| depth [m] | sea 1–7 | synthetic | sea 8–10 |",
        "| --- | --- | --- | --- |",
    ]
    for i, (lo, hi) in enumerate(DEPTH_BANDS_M):
        cells = []
        for k in (result["sea_train"], b["sim"], result["sea_test"]):
            _, _, frac, std = k["heave_std_by_depth"][i]
            cells.append("–" if std is None else f"{100 * frac:.0f} %: {std:.4f}")
        band = f"{lo:g}–{hi:g}" if hi < 1e4 else f"≥ {lo:g}"
        lines.append(f"| {band} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "All candidates:",
        "",
        "| " + " | ".join(b["params"]) + " | cost | " + " | ".join(TARGETS) + " |",
        "| " + " | ".join("---" for _ in range(len(b["params"]) + 1 + len(TARGETS))) + " |",
    ]
    for r in sorted(result["rows"], key=lambda r: r["cost"]):
        lines.append(
            "| "
            + " | ".join(f"{v:g}" for v in r["params"].values())
            + f" | {r['cost']:.4f} | "
            + " | ".join(f"{f(r['sim']):.4g}" for f in TARGETS.values())
            + " |"
        )
    return "\n".join(lines) + "\n"


def check_report(data_path, sea_path, train_ids, test_ids, command: str) -> tuple[str, dict]:
    """Markdown comparison of a dataset's kinematics (all its trajectories) with the sea's, and the
    worst relative error on train_ids over every quantity of TARGETS and REPORTED."""
    syn, tr, te = kinematics(data_path), kinematics(sea_path, train_ids), kinematics(sea_path, test_ids)
    lines = [
        f"# Kinematics of {Path(data_path).name} against the Snapir sea data",
        "",
        f"Made by `{command}`: {len(syn['trajectories'])} synthetic trajectories, all of them; sea "
        f"trajectories {train_ids} (fitted) and {test_ids} (the test split, only checked).",
        "",
        f"| quantity | sea {train_ids} | synthetic | error | sea {test_ids} | error |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    lines += _comparison_rows(tr, syn, te, fitted_column=False)
    errors = {name: _relative(f(syn), f(tr)) for name, f in {**TARGETS, **REPORTED}.items()}
    worst = max(errors, key=lambda k: abs(errors[k]) if np.isfinite(errors[k]) else -1.0)
    lines += [
        "",
        f"Largest error against sea {train_ids}: {worst} {100 * errors[worst]:+.0f} %. Units as in report.md.",
    ]
    return "\n".join(lines) + "\n", {"synthetic": syn, "sea_train": tr, "sea_test": te, "errors": errors}


def main(argv=None) -> int:
    ap = console.parser(prog="python -m auvsim.calibration.kinematics", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("measure", help="print the kinematics of a dataset")
    p.add_argument("--data", required=True)
    p.add_argument("--trajectories", default=None, help="ids such as 1-7 (default: all)")
    p = sub.add_parser("check", help="compare a generated dataset's kinematics with the sea's (markdown)")
    p.add_argument("--data", required=True)
    p.add_argument("--sea", required=True)
    p.add_argument("--trajectories", default="1-7")
    p.add_argument("--check", default="8-10")
    p.add_argument("--out", required=True, help="markdown file to write")
    p = sub.add_parser("fit", help="grid-search the Snapir hull/rudder fields against sea kinematics")
    p.add_argument("--sea", required=True)
    p.add_argument("--trajectories", default="1-7")
    p.add_argument("--check", default="8-10", help="sea trajectories only measured, never fitted")
    p.add_argument("--vehicle", default="snapir_a18d")
    p.add_argument(
        "--rudder0",
        type=float,
        nargs=3,
        default=None,
        help="rudder (area, lift slope, x) the area scale applies to (default: the file's)",
    )
    p.add_argument("--out", required=True)
    p.add_argument(
        "--grid",
        nargs=len(GRID),
        metavar=("LIFTS", "RUDDER_SCALES", "RATES", "FIN_CDS"),
        help="comma-separated grid values (default: "
        + " ".join(",".join(f"{v:g}" for v in g) for g in GRID.values())
        + ")",
    )
    args = ap.parse_args(argv)
    try:
        if args.cmd == "measure":
            print(json.dumps(kinematics(args.data, args.trajectories), indent=1))
            return 0
        if args.cmd == "check":
            command = "python -m auvsim.calibration.kinematics " + " ".join(sys.argv[1:] if argv is None else argv)
            text, _ = check_report(args.data, args.sea, args.trajectories, args.check, command)
            Path(args.out).parent.mkdir(parents=True, exist_ok=True)
            Path(args.out).write_text(text)
            print(text)
            return 0
        grid = (
            None if args.grid is None else {k: tuple(float(x) for x in v.split(",")) for k, v in zip(GRID, args.grid)}
        )
        res = fit(args.sea, args.trajectories, args.check, args.vehicle, args.rudder0, grid=grid)
    except (ValueError, OSError) as exc:
        return console.error("kinematics", exc)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    command = "python -m auvsim.calibration.kinematics " + " ".join(sys.argv[1:] if argv is None else argv)
    (out / "report.md").write_text(report(res, command))
    best = res["best"]
    (out / "fit.json").write_text(
        jsonio.dumps(
            {
                "params": best["params"],
                "cost": best["cost"],
                "sea_train": res["sea_train"],
                "sea_test": res["sea_test"],
                "synthetic": best["sim"],
            },
            indent=1,
        )
    )
    print(f"wrote {out / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
