"""Stress-test harness: estimators under maneuvers, beam loss, outages, noise and currents.

    auvsim stress --out out/stress [--grid NAME|FILE.toml] [--estimator SPEC ...] [--workers 2]
    (python -m auvsim.stress.run is the same command)

The grid (auvsim.stress.grid; packaged: `default`, a few minutes on 2 cores,
`overnight`, the full product, and `navigation`, INS/DVL outage bridging in
auvsim.stress.navigation) lists maneuvers, DVL conditions, noise levels and
currents; auvsim.stress.scenarios simulates them. Windows end at every ping
and keep invalid samples (with a validity mask): an estimator must estimate
or abstain, and the harness counts estimates, abstentions, NaNs returned
without abstaining (counted, then treated as abstentions) and crashes.

Metrics per estimator and scenario (auvsim.estimation.metrics; m/s², body
FRD): vector and per-axis RMSE, RMSE of windows ending inside an outage and
within after_outage_s after it, availability (fraction of DVL epochs with an
estimate), bias (mean error per axis). Output (auvsim.stress.report): a
terminal table, results.csv, results.json and report.md with heatmap.png,
outage.png, timeseries.png and availability.png. Estimators: zero, least
squares with several windows, and any --estimator (checkpoint .pt, ls:N or
module:callable).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from auvsim import console, memory, tomlio
from auvsim.data.windows import windows_from_arrays
from auvsim.estimation.interface import (
    PREDICT_TIMEOUT_S,
    EstimatorError,
    add_timeout_option,
    call_predict,
    check_label,
    check_timeout,
    load_estimator,
)
from auvsim.estimation.metrics import metrics, rmse
from auvsim.stress.grid import GridError, condition, raw_grid, validate_grid
from auvsim.stress.report import write_outputs
from auvsim.stress.scenarios import RECORD_S, plan_simulations, scenario_name, simulate

DEFAULT_ESTIMATORS = ("zero", "ls:2", "ls:4", "ls:8")
LOG = console.logger("stress")


def safe_predict(est, X, t, valid, name: str = "estimator", timeout_s: float = PREDICT_TIMEOUT_S):
    """(a, available, counts): never raises; NaN or infinity returned as available is counted
    and dropped; a crash, a hang (past timeout_s per 10,000 windows) or wrong shapes count as a crash
    with its reason in counts["crash_reason"]."""
    counts = {"crashes": 0, "silent_nan": 0, "crash_reason": None}
    try:
        a, ok = call_predict(est, name, X, t, valid, timeout_s)
    except EstimatorError as exc:  # a failing estimator is a result, not a harness failure
        counts["crashes"] = 1
        counts["crash_reason"] = str(exc)
        return np.full((len(X), 3), np.nan), np.zeros(len(X), bool), counts
    silent = ok & ~np.isfinite(a).all(1)
    counts["silent_nan"] = int(silent.sum())
    return a, ok & ~silent, counts


def evaluate_scenarios(records: list[dict], estimators: dict, grid: dict, timeout_s: float = PREDICT_TIMEOUT_S):
    """Metrics per (scenario, estimator) and the per-window predictions for the figures."""
    n_max = max([int(grid["window"])] + [getattr(e, "window", 1) for e in estimators.values()])
    after = float(grid["after_outage_s"])
    by_scen = {}
    for rec in records:
        w = windows_from_arrays(rec["v_body"], rec["time_s"], rec["label"], n_max, "mask", valid=rec["valid"])
        if w is None:
            continue
        X, T, V, Y, idx = w
        s = by_scen.setdefault(scenario_name(rec), {"rec": rec, "X": [], "T": [], "V": [], "Y": [], "veh": []})
        (
            s["X"].append(X),
            s["T"].append(T),
            s["V"].append(V),
            s["Y"].append(Y),
            s["veh"].append(np.full(len(Y), rec["vehicle"])),
        )
    rows, preds, reported = [], {}, set()
    for name, s in by_scen.items():
        X, T, V, Y = (np.concatenate(s[k]) for k in ("X", "T", "V", "Y"))
        rec = s["rec"]
        stamp = T[:, -1]
        cond = rec["condition"]
        spec = condition(grid, cond)
        t0, out_len = (spec.outage_start_s, spec.outage_s) if spec.is_outage else (0.0, None)
        inside = (stamp >= t0) & (stamp < t0 + out_len) if out_len else np.zeros(len(Y), bool)
        post = (stamp >= t0 + out_len) & (stamp < t0 + out_len + after) if out_len else np.zeros(len(Y), bool)
        for ename, est in estimators.items():
            a, ok, counts = safe_predict(est, X, T, V, ename, timeout_s)
            if counts["crash_reason"] and ename not in reported:
                reported.add(ename)
                LOG.warning(f"{counts['crash_reason']} (scenario {name}; counted as a crash)")
            m = metrics(a, ok, Y)
            rows.append(
                {
                    "scenario": name,
                    "maneuver": rec["maneuver"],
                    "condition": cond,
                    "noise_mps": rec["noise_mps"],
                    "current_mps": rec["current_mps"],
                    "estimator": ename,
                    "windows": int(len(Y)),
                    "rmse": m["rmse"],
                    **{f"rmse_{ax}": v for ax, v in zip("xyz", m["rmse_xyz"])},
                    "rmse_in_outage": rmse(a, ok, Y, inside) if out_len else float("nan"),
                    "rmse_after_outage": rmse(a, ok, Y, post) if out_len else float("nan"),
                    "availability": m["availability"],
                    **{f"bias_{ax}": v for ax, v in zip("xyz", m["bias_xyz"])},
                    "estimates": int(ok.sum()),
                    "abstentions": int((~ok).sum()) - counts["silent_nan"],
                    "silent_nan": counts["silent_nan"],
                    "crashes": counts["crashes"],
                    "crash_reason": counts["crash_reason"],
                }
            )
            preds[(name, ename)] = (stamp, a, ok, Y, np.concatenate(s["veh"]))
    return rows, preds


#: memory per vehicle-second of one stress simulation, and per DVL on it, and of a kept DVL record
#: (measured here: 32 against 4 vehicles x 300 s with 11 DVLs, peak RSS +27 MB)
SIM_BYTES_PER_VEHICLE_S, DVL_BYTES_PER_VEHICLE_S, RECORD_BYTES_PER_VEHICLE_S = 400, 300, 64


def stress_bytes(grid: dict, sims: list, workers: int) -> int:
    """Peak memory [bytes] of a grid: its largest simulations in flight plus every DVL record kept."""
    vs = int(grid["vehicles_per_scenario"]) * float(grid["duration_s"]) / RECORD_S
    most = max((len(s["dvls"]) for s in sims), default=0)
    in_flight = max(workers, 1) * vs * (SIM_BYTES_PER_VEHICLE_S + DVL_BYTES_PER_VEHICLE_S * most)
    return int(in_flight + sum(len(s["dvls"]) for s in sims) * vs * RECORD_BYTES_PER_VEHICLE_S)


def run_grid(
    grid: dict, estimator_specs, out: Path, workers: int = 1, timeout_s: float = PREDICT_TIMEOUT_S
) -> list[dict]:
    t0 = time.perf_counter()
    estimators = {}
    for spec in estimator_specs:
        est = load_estimator(spec)
        name = getattr(est, "name", str(spec))
        check_label(est, str(spec), grid["label"])  # before anything is simulated
        estimators[name if name not in estimators else str(spec)] = est
    sims = plan_simulations(grid)
    memory.check(
        stress_bytes(grid, sims, workers),
        f"the grid ({len(sims)} simulations of {grid['vehicles_per_scenario']} vehicles x {grid['duration_s']:g} s, "
        f"{max(workers, 1)} at a time, and their DVL records)",
        "lower vehicles_per_scenario, duration_s, the conditions or --workers",
    )
    records = []
    if workers > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
            for recs in pool.map(simulate, [grid] * len(sims), sims, range(len(sims))):
                records += recs
    else:
        with console.progress(total=len(sims), desc="stress", unit="simulations") as bar:
            for i, sim in enumerate(sims):
                records += simulate(grid, sim, i)
                bar.update()
    rows, preds = evaluate_scenarios(records, estimators, grid, timeout_s)
    extra = [str(s) for s in estimator_specs if str(s) not in DEFAULT_ESTIMATORS]
    text = write_outputs(rows, preds, grid, out, time.perf_counter() - t0, extra)
    print(text)
    return rows


def _override(raw: dict, assignment: str) -> None:
    """Apply one --set KEY=VALUE to a grid's TOML dict (bare words are strings)."""
    key, sep, value = assignment.partition("=")
    if not sep or not key.strip():
        raise GridError(f"--set expects key=value, got {assignment!r}")
    try:
        raw[key.strip()] = tomlio.loads(f"v = {value}")["v"]
    except tomlio.TOMLDecodeError:
        raw[key.strip()] = value


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim stress", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/stress")
    ap.add_argument(
        "--grid",
        help="grid TOML file, or a packaged grid: default (a few minutes on 2 cores), "
        "overnight (full grid) or navigation (INS/DVL outage bridging, auvsim.stress.navigation)",
    )
    ap.add_argument(
        "--estimator",
        action="append",
        default=[],
        help="extra estimator: checkpoint .pt, ls:N, zero or module:callable (repeatable)",
    )
    ap.add_argument("--seed", type=int, help="override the grid's seed")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a grid key (value in TOML syntax), e.g. innovation_gate=false or imus='[\"tactical\"]'",
    )
    ap.add_argument("--workers", type=int, default=1, help="processes simulating the scenarios")
    add_timeout_option(ap)
    args = ap.parse_args(argv)
    try:
        raw = raw_grid(args.grid)
        for assignment in args.set:
            _override(raw, assignment)
        if raw.get("kind") == "navigation":
            from auvsim.stress.navigation import run_navigation_grid

            if args.seed is not None:
                raw["seed"] = args.seed
            rows = run_navigation_grid(raw, args.estimator, Path(args.out), args.workers)
            print(f"{len(rows)} navigation records")
            print(f"wrote {Path(args.out) / 'report.md'}")
            return 0
        grid = validate_grid(raw)
        if args.seed is not None:
            grid["seed"] = args.seed
        timeout_s = check_timeout(args.estimator_timeout)
        run_grid(grid, list(DEFAULT_ESTIMATORS) + args.estimator, Path(args.out), args.workers, timeout_s)
    except (GridError, ValueError, FileNotFoundError) as exc:
        return console.error("auvsim stress", exc)
    print(f"wrote {Path(args.out) / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
