"""Stress-test harness: estimators under maneuvers, beam loss, outages, noise and currents.

    python -m auvsim.stress.run --out out/stress [--grid FILE.toml] [--estimator SPEC ...] [--workers 2]

The grid (TOML; packaged in auvsim/stress/grids/: `default`, a few minutes on
2 cores, and `overnight`, the full product) lists maneuvers, DVL
conditions, noise levels and currents. Each maneuver × current × seabed is
simulated once (seeded); every DVL condition × noise level on that seabed is
a separate DVL on the same motion with the same noise streams, so conditions
compare paired. Windows end at every ping and keep invalid samples (with a
validity mask): an estimator must estimate or abstain, and the harness counts
estimates, abstentions, NaNs returned without abstaining (counted, then
treated as abstentions) and crashes.

Metrics per estimator and scenario (m/s², body FRD): vector and per-axis
RMSE, RMSE of windows ending inside the outage and within after_outage_s after
it, availability (fraction of DVL epochs with an estimate), bias (mean error
per axis). Output: a terminal table, results.csv, results.json and report.md
with heatmap.png, outage.png and timeseries.png. Estimators: zero, least
squares with several windows, and any --estimator (checkpoint .pt or
module:callable).
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
import time
from importlib import resources
from pathlib import Path

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from auvsim import jsonio
from auvsim.data.labels import LABELS
from auvsim.data.windows import windows_from_arrays
from auvsim.dynamics.simulate import run
from auvsim.dynamics.world import World
from auvsim.environment.current import CurrentConfig
from auvsim.environment.seabed import SeabedConfig
from auvsim.estimation.interface import EstimatorError, call_predict, check_label, load_estimator
from auvsim.guidance.maneuvers import MissionController
from auvsim.rng import vehicle_seeds
from auvsim.sensors.dvl import DVL, BurstLoss, DVLConfig, Outage

MANEUVER_KINDS = ("straight", "turns", "zigzag", "figure_eight", "dive_climb", "speed_change")
CONDITIONS = ("nominal", "one_beam", "two_beams", "random_p05", "random_p20", "bursty", "outage_5",
              "outage_30", "outage_120", "near_max_range", "steep_terrain")
DEFAULT_ESTIMATORS = ("zero", "ls:2", "ls:4", "ls:8")
GRID_KEYS = {"name", "seed", "vehicle", "vehicles_per_scenario", "duration_s", "label", "window", "maneuvers",
             "currents_mps", "noise_mps", "conditions", "full_grid", "outage_start_s", "after_outage_s"}
DEPTH_M = 15.0


class GridError(ValueError):
    """A stress grid that cannot be run; the message names the key."""


def packaged_grids() -> list[str]:
    """Names of the grids shipped in auvsim/stress/grids/ (default, overnight)."""
    return sorted(p.name[:-5] for p in resources.files("auvsim.stress.grids").iterdir() if p.name.endswith(".toml"))


def _raw_grid(path=None) -> dict:
    """The grid's TOML as a dict, unvalidated (its `kind` decides which harness runs it)."""
    if path is None or path in packaged_grids():
        return tomllib.loads(resources.files("auvsim.stress.grids").joinpath(f"{path or 'default'}.toml").read_text())
    p = Path(path)
    if not p.exists():
        raise GridError(f"grid file {p} does not exist")
    return tomllib.loads(p.read_text())


def load_grid(path=None) -> dict:
    """A validated grid from a TOML file, or a packaged grid by name (see packaged_grids)."""
    grid = _raw_grid(path)
    unknown = sorted(set(grid) - GRID_KEYS)
    if unknown:
        raise GridError(f"grid: unknown key(s) {unknown}")
    for key in ("maneuvers", "conditions"):
        allowed = MANEUVER_KINDS if key == "maneuvers" else CONDITIONS
        bad = sorted(set(grid.get(key, [])) - set(allowed))
        if bad or not grid.get(key):
            raise GridError(f"grid.{key}: unknown {bad} (known: {list(allowed)})")
    if grid.get("label", "vdot_b") not in LABELS:
        raise GridError(f"grid.label: one of {sorted(LABELS)}")
    dur = float(grid.get("duration_s", 300.0))
    for c in grid["conditions"]:
        if c.startswith("outage_") and grid.get("outage_start_s", 150.0) + float(c.split("_")[1]) > dur:
            raise GridError(f"grid.conditions: {c} starting at {grid.get('outage_start_s', 150.0)} s does not fit "
                            f"in duration_s = {dur}")
    return grid


def mission(kind: str, duration: float, heading_deg: float) -> dict:
    """A single-maneuver mission of `kind` (see MANEUVER_KINDS)."""
    start = {"speed_mps": 2.0, "depth_m": DEPTH_M, "heading_deg": heading_deg}
    if kind == "straight":
        segs = [{"type": "straight", "duration_s": duration}]
    elif kind == "turns":
        n = int(duration // 50)
        segs = [{"type": "heading_change", "delta_deg": 90.0 * (-1) ** k, "duration_s": duration / n} for k in range(n)]
    elif kind == "zigzag":
        segs = [{"type": "zigzag", "rudder_deg": 20.0, "switch_deg": 20.0, "duration_s": duration}]
    elif kind == "figure_eight":
        segs = [{"type": "figure_eight", "rudder_deg": 15.0, "duration_s": duration}]
    elif kind == "dive_climb":
        n = int(duration // 75)
        segs = [{"type": "dive" if k % 2 == 0 else "climb", "depth_m": DEPTH_M + 10.0 * ((k + 1) % 2),
                 "duration_s": duration / n} for k in range(n)]
    elif kind == "speed_change":
        n = int(duration // 60)
        segs = [{"type": "speed_change", "speed_mps": 1.2 if k % 2 == 0 else 2.5, "duration_s": duration / n}
                for k in range(n)]
    else:
        raise GridError(f"unknown maneuver {kind!r}")
    return {"name": kind, "start": start, "segments": segs}


def dvl_for(condition: str, noise: float, grid: dict) -> DVLConfig:
    dur = float(grid.get("duration_s", 300.0))
    t0 = float(grid.get("outage_start_s", 150.0))
    base = DVLConfig(horizontal_noise_mps=noise)
    if condition == "one_beam":
        return dataclasses.replace(base, outages=(Outage(0.0, dur, (1,)),))
    if condition == "two_beams":
        return dataclasses.replace(base, outages=(Outage(0.0, dur, (1, 2)),))
    if condition == "random_p05":
        return dataclasses.replace(base, loss_probability=0.05)
    if condition == "random_p20":
        return dataclasses.replace(base, loss_probability=0.2)
    if condition == "bursty":
        return dataclasses.replace(base, burst=BurstLoss(p_good_to_bad=0.05, p_bad_to_good=0.2))
    if condition.startswith("outage_"):
        return dataclasses.replace(base, outages=(Outage(t0, t0 + float(condition.split("_")[1])),))
    return base


def seabed_for(condition: str) -> tuple[str, SeabedConfig]:
    """Seabed key and config: near_max_range puts a rough bottom (1.5 m RMS) at 0.99 × 90 m × cos 30°
    below the cruise depth, so the lock comes and goes with the relief and the attitude."""
    if condition == "near_max_range":
        return "deep", SeabedConfig(kind="rough", depth_m=float(DEPTH_M + 0.99 * 90.0 * np.cos(np.radians(30))),
                                    size_m=3000, roughness_m=1.5)
    if condition == "steep_terrain":
        return "canyon", SeabedConfig(kind="canyon", depth_m=45.0, size_m=3000, seed=3, canyon_depth_m=30.0,
                                      canyon_width_m=60.0, canyon_wall_m=12.0)
    return "nominal", SeabedConfig(kind="rough", depth_m=60.0, size_m=3000, roughness_m=1.0)


def plan_simulations(grid: dict) -> list[dict]:
    """One entry per simulation: maneuver, current, seabed, and its DVLs (condition, noise)."""
    noises, currents = list(grid.get("noise_mps", [0.02])), list(grid.get("currents_mps", [0.0]))
    nominal_noise = 0.02 if 0.02 in noises else noises[0]
    full = bool(grid.get("full_grid", False))
    sims = {}
    for m in grid["maneuvers"]:
        for ci, cur in enumerate(currents):
            for cond in grid["conditions"]:
                for noise in noises:
                    if not full and (noise != nominal_noise or ci > 0) and cond != "nominal":
                        continue
                    if not full and noise != nominal_noise and ci > 0:
                        continue
                    key, seabed = seabed_for(cond)
                    sims.setdefault((m, cur, key), {"maneuver": m, "current": cur, "seabed": seabed,
                                                     "dvls": []})["dvls"].append((cond, noise))
    return list(sims.values())


def simulate(grid: dict, sim: dict, index: int) -> list[dict]:
    """Run one simulation; returns one record per (DVL, vehicle) with the DVL arrays."""
    n = int(grid.get("vehicles_per_scenario", 3))
    dur = float(grid.get("duration_s", 300.0))
    ss = np.random.SeedSequence(int(grid.get("seed", 0)), spawn_key=(index,))
    seeds = vehicle_seeds(ss, n)
    headings = np.random.default_rng(ss).uniform(-180, 180, n)
    missions = [mission(sim["maneuver"], dur, float(h)) for h in headings]
    cur = [CurrentConfig(speed_mps=sim["current"], direction_deg=float(d), sigma_mps=0.0)
           for d in np.random.default_rng(np.random.SeedSequence(ss.entropy, spawn_key=(index, 1))).uniform(0, 360, n)]
    world = World(grid.get("vehicle", "snapir_a18d"), n=n, currents=cur, current_seed=seeds, seabed=sim["seabed"])
    MissionController.initial_state(world, missions)
    dvls = [DVL(dvl_for(c, s, grid), seeds) for c, s in sim["dvls"]]
    run(world, dur, MissionController(world, missions, 0.1), control_every=10, record_every=100, sensors=dvls)
    label = LABELS[grid.get("label", "vdot_b")]
    out = []
    for (cond, noise), dvl in zip(sim["dvls"], dvls):
        r = dvl.result()
        for i in range(n):
            out.append({"maneuver": sim["maneuver"], "condition": cond, "noise_mps": noise, "current_mps": sim["current"],
                        "vehicle": i, "time_s": r["time_s"], "v_body": r["velocity_body_mps"][:, i],
                        "valid": r["bottom_lock"][:, i].astype(bool), "label": r[label][:, i]})
    return out


def scenario_name(rec) -> str:
    return f"{rec['maneuver']}/{rec['condition']}/noise{rec['noise_mps']:g}/current{rec['current_mps']:g}"


def safe_predict(est, X, t, valid, name: str = "estimator"):
    """(a, available, counts): never raises; NaN or infinity returned as available is counted
    and dropped; a crash, a hang (estimators.PREDICT_TIMEOUT_S) or wrong shapes count as a crash
    with its reason in counts["crash_reason"]."""
    counts = {"crashes": 0, "silent_nan": 0, "crash_reason": None}
    try:
        a, ok = call_predict(est, name, X, t, valid)
    except EstimatorError as exc:  # a failing estimator is a result, not a harness failure
        counts["crashes"] = 1
        counts["crash_reason"] = str(exc)
        return np.full((len(X), 3), np.nan), np.zeros(len(X), bool), counts
    silent = ok & ~np.isfinite(a).all(1)
    counts["silent_nan"] = int(silent.sum())
    return a, ok & ~silent, counts


def evaluate_scenarios(records: list[dict], estimators: dict, grid: dict):
    """Metrics per (scenario, estimator) and the per-window predictions for the figures."""
    window = int(grid.get("window", 10))
    n_max = max([window] + [getattr(e, "window", 1) for e in estimators.values()])
    t0 = float(grid.get("outage_start_s", 150.0))
    after = float(grid.get("after_outage_s", 20.0))
    by_scen = {}
    for rec in records:
        w = windows_from_arrays(rec["v_body"], rec["time_s"], rec["label"], n_max, "mask", valid=rec["valid"])
        if w is None:
            continue
        X, T, V, Y, idx = w
        s = by_scen.setdefault(scenario_name(rec), {"rec": rec, "X": [], "T": [], "V": [], "Y": [], "veh": []})
        s["X"].append(X), s["T"].append(T), s["V"].append(V), s["Y"].append(Y), s["veh"].append(np.full(len(Y), rec["vehicle"]))
    rows, preds, reported = [], {}, set()
    for name, s in by_scen.items():
        X, T, V, Y = (np.concatenate(s[k]) for k in ("X", "T", "V", "Y"))
        rec = s["rec"]
        stamp = T[:, -1]
        cond = rec["condition"]
        out_len = float(cond.split("_")[1]) if cond.startswith("outage_") else None
        inside = (stamp >= t0) & (stamp < t0 + out_len) if out_len else np.zeros(len(Y), bool)
        post = (stamp >= t0 + out_len) & (stamp < t0 + out_len + after) if out_len else np.zeros(len(Y), bool)
        for ename, est in estimators.items():
            a, ok, counts = safe_predict(est, X, T, V, ename)
            if counts["crash_reason"] and ename not in reported:
                reported.add(ename)
                print(f"stress: {counts['crash_reason']} (scenario {name}; counted as a crash)", file=sys.stderr)
            e = a - Y

            def rmse(sel):
                sel = sel & ok
                return float(np.sqrt(np.mean(np.sum(e[sel] ** 2, 1)))) if sel.any() else float("nan")

            good = ok
            rows.append({"scenario": name, "maneuver": rec["maneuver"], "condition": cond, "noise_mps": rec["noise_mps"],
                         "current_mps": rec["current_mps"], "estimator": ename, "windows": int(len(Y)),
                         "rmse": rmse(np.ones(len(Y), bool)),
                         **{f"rmse_{ax}": float(np.sqrt(np.mean(e[good, i] ** 2))) if good.any() else float("nan")
                            for i, ax in enumerate("xyz")},
                         "rmse_in_outage": rmse(inside) if out_len else float("nan"),
                         "rmse_after_outage": rmse(post) if out_len else float("nan"),
                         "availability": float(ok.mean()),
                         **{f"bias_{ax}": float(e[good, i].mean()) if good.any() else float("nan") for i, ax in enumerate("xyz")},
                         "estimates": int(ok.sum()), "abstentions": int((~ok).sum()) - counts["silent_nan"],
                         "silent_nan": counts["silent_nan"], "crashes": counts["crashes"],
                         "crash_reason": counts["crash_reason"]})
            preds[(name, ename)] = (stamp, a, ok, Y, np.concatenate(s["veh"]))
    return rows, preds


def write_outputs(rows, preds, grid, out: Path, wall_s: float, extra_specs=()) -> str:
    out.mkdir(parents=True, exist_ok=True)
    keys = list(rows[0])
    with open(out / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    (out / "results.json").write_text(jsonio.dumps({"grid": grid, "wall_s": wall_s, "rows": rows}, indent=2))
    ests = list(dict.fromkeys(r["estimator"] for r in rows))
    scens = list(dict.fromkeys(r["scenario"] for r in rows))
    M = np.full((len(scens), len(ests)), np.nan)
    for r in rows:
        M[scens.index(r["scenario"]), ests.index(r["estimator"])] = r["rmse"]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    # RMSE relative to a reference least squares per scenario (log2), so that estimators differ
    # visibly whatever the scenario's scale; abstained cells (no estimate at all) in grey
    ref = next((e for e in ("ls4", "ls2", "ls8") if e in ests), ests[0])
    rel = np.log2(M / M[:, [ests.index(ref)]])
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.patches import Patch
    cmap = plt.get_cmap("RdBu_r").with_extremes(bad="0.75")
    fig, ax = plt.subplots(figsize=(4 + 1.2 * len(ests), 1.5 + 0.16 * len(scens)))
    im = ax.imshow(np.ma.masked_invalid(rel), aspect="auto", cmap=cmap, norm=TwoSlopeNorm(0.0, -2.0, 2.0))
    ax.set_xticks(range(len(ests)), ests, rotation=30, ha="right")
    ax.set_yticks(range(len(scens)), scens, fontsize=7)
    cb = fig.colorbar(im, ax=ax, pad=0.02)
    cb.set_label(f"log2(RMSE / RMSE of {ref}); < 0 better than {ref}")
    ax.legend(handles=[Patch(color="0.75", label=f"no ratio: the estimator or {ref} abstained")], loc="upper left",
              bbox_to_anchor=(0.0, 1.0 + 3.0 / len(scens)), fontsize=8, frameon=False)
    ax.set_title(f"RMSE by scenario relative to {ref} ({grid.get('label', 'vdot_b')}, body FRD)", pad=28)
    fig.savefig(out / "heatmap.png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    # RMSE against outage length (nominal noise, first current)
    outs = sorted({float(r["condition"].split("_")[1]) for r in rows if r["condition"].startswith("outage_")})
    if outs:
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        silent = [[], []]
        for e in ests:
            for j, key in enumerate(("rmse_in_outage", "rmse_after_outage")):
                vals = [_finite_mean([r[key] for r in rows if r["estimator"] == e and r["condition"] == f"outage_{L:g}"])
                        for L in outs]
                if np.isfinite(vals).any():
                    ax[j].plot(outs, vals, "o-", label=e, color=f"C{ests.index(e) % 10}")  # same colour in both panels
                else:
                    silent[j].append(e)
                ax[j].set(xlabel="outage length [s]", ylabel=f"RMSE [m/s²] ({grid.get('label', 'vdot_b')}, body FRD)",
                          xscale="log",
                          title="inside the outage" if j == 0 else f"{grid.get('after_outage_s', 20.0):g} s after it")
        for j in range(2):
            ax[j].legend(fontsize=8)
            if silent[j]:
                ax[j].text(0.02, 0.02, "no estimate: " + ", ".join(silent[j]), transform=ax[j].transAxes, fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "outage.png", dpi=90)
        plt.close(fig)
        around = [s for s in scens if "/outage_30/" in s]  # prefer a maneuvering scenario
        scen = next((s for s in around if not s.startswith("straight/")), around[0] if around else None)
        if scen:
            t0 = float(grid.get("outage_start_s", 150.0))
            fig, ax = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
            for i, axis in enumerate("xyz"):
                first = True
                for e in ests:
                    stamp, a, ok, Y, veh = preds[(scen, e)]
                    sel = (veh == 0) & (stamp > t0 - 40) & (stamp < t0 + 70)
                    if first:
                        ax[i].plot(stamp[sel], Y[sel, i], "k", lw=2, label="truth")
                        first = False
                    ax[i].plot(stamp[sel], np.where(ok[sel], a[sel, i], np.nan), lw=1, label=e)
                ax[i].axvspan(t0, t0 + 30, color="0.85", label="outage")
                ax[i].set(ylabel=f"{grid.get('label', 'vdot_b')} {axis} [m/s²] (body FRD)")
            ax[0].set(title=f"{scen}, vehicle 0 (gaps: estimator abstains)")
            ax[2].set(xlabel="t [s]")
            ax[0].legend(fontsize=7, ncol=4)
            fig.tight_layout()
            fig.savefig(out / "timeseries.png", dpi=90)
            plt.close(fig)
    availability_figure(rows, out / "availability.png")
    text = table(rows)
    figs = "\n".join(f"![{n}]({n}.png)" for n in ("heatmap", "availability", "outage", "timeseries")
                     if (out / f"{n}.png").exists())
    (out / "report.md").write_text(
        f"# auvsim stress test\n\nGrid `{grid.get('name', 'custom')}`, seed {grid.get('seed', 0)}, label "
        f"{grid.get('label', 'vdot_b')}, {grid.get('vehicles_per_scenario', 3)} vehicles × "
        f"{grid.get('duration_s', 300.0):g} s per scenario, {wall_s:.0f} s wall.\n\n"
        f"Reproduce: `python -m auvsim.stress.run --out OUT --grid GRID --seed {grid.get('seed', 0)}"
        f"{''.join(f' --estimator {e}' for e in extra_specs)}` with this grid (results.json holds it).\n\n"
        f"{summary_tables(rows)}\n\n{figs}\n\nAll rows:\n\n```\n{text}\n```\n")
    return text


def availability_by_condition(rows) -> tuple[list[str], list[str], np.ndarray]:
    """(conditions, estimators, A [conditions, estimators]): availability (share of DVL epochs with an
    estimate) averaged over the maneuvers, noise levels and currents of each DVL condition."""
    conds = list(dict.fromkeys(r["condition"] for r in rows))
    ests = list(dict.fromkeys(r["estimator"] for r in rows))
    A = np.array([[_finite_mean([r["availability"] for r in rows if r["condition"] == c and r["estimator"] == e])
                   for e in ests] for c in conds])
    return conds, ests, A


def availability_figure(rows, path: Path):
    """Grouped bars: availability per DVL condition and estimator."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    conds, ests, A = availability_by_condition(rows)
    fig, ax = plt.subplots(figsize=(max(8, 0.9 * len(conds) + 2), 4))
    w = 0.8 / len(ests)
    x = np.arange(len(conds))
    for j, e in enumerate(ests):
        ax.bar(x - 0.4 + (j + 0.5) * w, A[:, j], w, label=e, color=f"C{j % 10}")
    ax.set_xticks(x, conds, rotation=30, ha="right")
    ax.set(ylabel="availability", ylim=(0, 1.05),
           title="availability (share of DVL epochs with an estimate) by DVL condition,\n"
                 "mean over maneuvers, noise and current")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return fig


def summary_tables(rows) -> str:
    """Markdown: RMSE per maneuver on the nominal DVL, and per DVL condition the mean over the
    maneuvers (availability in brackets), at the noise and current the other conditions use;
    then the nominal condition at the other noise levels and currents."""
    ests = list(dict.fromkeys(r["estimator"] for r in rows))
    others = [r for r in rows if r["condition"] != "nominal"] or rows
    noise0 = max(set(r["noise_mps"] for r in others), key=[r["noise_mps"] for r in others].count)
    current0 = min(r["current_mps"] for r in rows)
    base = [r for r in rows if r["noise_mps"] == noise0 and r["current_mps"] == current0]
    cell = {(r["maneuver"], r["condition"], r["noise_mps"], r["current_mps"], r["estimator"]): r for r in rows}
    head = "| {} | " + " | ".join(ests) + " |\n| --- |" + " --- |" * len(ests)
    lines = [f"RMSE (m/s², body FRD) per maneuver, nominal DVL, noise {noise0:g} m/s, current {current0:g} m/s:", "",
             head.format("maneuver")]
    for m in dict.fromkeys(r["maneuver"] for r in base):
        vals = [cell.get((m, "nominal", noise0, current0, e)) for e in ests]
        lines.append(f"| {m} | " + " | ".join(f"{v['rmse']:.4f}" if v else "–" for v in vals) + " |")
    lines += ["", "Per DVL condition, mean over the maneuvers (availability in brackets):", "", head.format("condition")]
    for c in dict.fromkeys(r["condition"] for r in base):
        cells = []
        for e in ests:
            sel = [r for r in base if r["condition"] == c and r["estimator"] == e]
            rm, av = _finite_mean([r["rmse"] for r in sel]), _finite_mean([r["availability"] for r in sel])
            cells.append(f"{rm:.4f} ({av:.2f})" if np.isfinite(rm) else f"– ({av:.2f})")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    for r0 in sorted({(r["noise_mps"], r["current_mps"]) for r in rows} - {(noise0, current0)}):
        sel = {e: _finite_mean([r["rmse"] for r in rows if r["condition"] == "nominal" and r["estimator"] == e
                                and (r["noise_mps"], r["current_mps"]) == r0]) for e in ests}
        lines.append(f"| nominal, noise {r0[0]:g} m/s, current {r0[1]:g} m/s | "
                     + " | ".join(f"{v:.4f}" if np.isfinite(v) else "–" for v in sel.values()) + " |")
    crashed = sorted({(r["estimator"], r["crash_reason"]) for r in rows if r.get("crash_reason")})
    lines += [""] + [f"Crashed: {e}: {why}" for e, why in crashed] if crashed else []
    return "\n".join(lines)


def _finite_mean(values) -> float:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else float("nan")


def table(rows) -> str:
    lines = [f"{'scenario':<52} {'estimator':<22} {'RMSE':>7} {'in-out':>7} {'after':>7} {'avail':>6} {'abst':>5} {'nan':>4} {'crash':>5}"]
    for r in rows:
        lines.append(f"{r['scenario']:<52} {r['estimator'][:22]:<22} {r['rmse']:7.4f} {r['rmse_in_outage']:7.4f} "
                     f"{r['rmse_after_outage']:7.4f} {r['availability']:6.2f} {r['abstentions']:5d} {r['silent_nan']:4d} {r['crashes']:5d}")
    return "\n".join(lines)


def run_grid(grid: dict, estimator_specs, out: Path, workers: int = 1) -> list[dict]:
    t0 = time.perf_counter()
    estimators = {}
    for spec in estimator_specs:
        est = load_estimator(spec)
        name = getattr(est, "name", str(spec))
        check_label(est, str(spec), grid.get("label", "vdot_b"))   # before anything is simulated
        estimators[name if name not in estimators else str(spec)] = est
    sims = plan_simulations(grid)
    records = []
    if workers > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor
        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
            for recs in pool.map(simulate, [grid] * len(sims), sims, range(len(sims))):
                records += recs
    else:
        for i, sim in enumerate(sims):
            records += simulate(grid, sim, i)
            print(f"\r  simulated {i + 1}/{len(sims)}", end="", file=sys.stderr, flush=True)
        print(file=sys.stderr)
    rows, preds = evaluate_scenarios(records, estimators, grid)
    extra = [str(s) for s in estimator_specs if str(s) not in DEFAULT_ESTIMATORS]
    text = write_outputs(rows, preds, grid, out, time.perf_counter() - t0, extra)
    print(text)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m auvsim.stress.run", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/stress")
    ap.add_argument("--grid", help="grid TOML file, or a packaged grid: default (a few minutes on 2 cores), "
                                    "overnight (full grid) or navigation (INS/DVL outage bridging, auvsim.stress.navigation)")
    ap.add_argument("--estimator", action="append", default=[],
                    help="extra estimator: checkpoint .pt, ls:N, zero or module:callable (repeatable)")
    ap.add_argument("--seed", type=int, help="override the grid's seed")
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args(argv)
    try:
        raw = _raw_grid(args.grid)
        if raw.get("kind") == "navigation":
            from auvsim.stress.navigation import run_navigation_grid
            if args.seed is not None:
                raw["seed"] = args.seed
            rows = run_navigation_grid(raw, args.estimator, Path(args.out), args.workers)
            print(f"{len(rows)} navigation records")
            print(f"wrote {Path(args.out) / 'report.md'}")
            return 0
        grid = load_grid(args.grid)
        if args.seed is not None:
            grid["seed"] = args.seed
        run_grid(grid, list(DEFAULT_ESTIMATORS) + args.estimator, Path(args.out), args.workers)
    except (GridError, ValueError, FileNotFoundError) as exc:
        print(f"stress: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {Path(args.out) / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
