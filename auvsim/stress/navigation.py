"""Navigation stress grid: DVL outages bridged in an INS/DVL EKF, scored in position error.

    auvsim stress --grid navigation --out DIR [--estimator SPEC ...] [--workers 2]

For each maneuver of the grid, `vehicles` trajectories are generated (the grid's
preset with that maneuver only). On each, the EKF (auvsim.navigation.filter, tuned to the
dataset's sensors) runs through a DVL outage of each length starting at
`outage_start_s`, once per navigation mode and estimator:
  ins_only       no DVL inside the outage (estimator "none")
  bridge         body velocity propagated from the filter's velocity at the outage start
                 with the estimator's acceleration, as a pseudo-measurement
  accel_update   the estimated acceleration as a filter measurement
Estimators: zero, ls4 (least squares over 4 pings), truth (the true vdot_b at the
pings: the upper bound of bridging) and any --estimator (auvsim.estimation.interface specs).
Records in DIR/results.json: scenario, estimator, nav_mode, outage_s,
pos_error_end_m (horizontal, at the end of the outage), vertical_error_end_m,
vel_error_end_mps, pos_error_start_m, growth_m (horizontal error each second of
the outage). Figure DIR/position_error.png: horizontal error against time in
outage per mode and estimator (mean over scenarios), one panel per length.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from auvsim import console, frames, jsonio
from auvsim.checks import check_kinds
from auvsim.estimation.interface import check_label, load_estimator
from auvsim.estimation.least_squares import LeastSquares, ZeroPredictor
from auvsim.navigation.filter import MODES, nav_config, run_filter

GRID_KEYS = {
    "kind",
    "name",
    "seed",
    "preset",
    "vehicles",
    "duration_s",
    "maneuvers",
    "outages_s",
    "outage_start_s",
    "modes",
    "estimators",
    "window",
    "imu",
}


class NavGridError(ValueError):
    """A navigation grid that cannot run; the message names the key."""


#: the kind of each key (auvsim.checks)
KINDS = {
    "kind": "str",
    "name": "str",
    "seed": "int",
    "preset": "str",
    "vehicles": "int",
    "duration_s": "number",
    "maneuvers": "strs",
    "outages_s": "numbers",
    "outage_start_s": "number",
    "modes": "strs",
    "estimators": "strs",
    "window": "int",
    "imu": "str",
}


def check_grid(grid: dict) -> dict:
    """A navigation grid checked key by key (NavGridError naming the key)."""
    check_kinds(grid, KINDS, "grid", NavGridError)
    missing = sorted({"duration_s", "outage_start_s", "outages_s"} - set(grid))
    if missing:
        raise NavGridError(f"grid: missing key(s) {missing}")
    for key in ("vehicles", "window"):
        if key in grid and grid[key] < 1:
            raise NavGridError(f"grid.{key}: must be >= 1, got {grid[key]}")
    if not grid["duration_s"] > 0:
        raise NavGridError(f"grid.duration_s: must be > 0, got {grid['duration_s']}")
    unknown = sorted(set(grid) - GRID_KEYS)
    if unknown:
        raise NavGridError(f"grid: unknown key(s) {unknown} (known: {sorted(GRID_KEYS)})")
    bad = sorted(set(grid.get("modes", MODES)) - set(MODES))
    if bad:
        raise NavGridError(f"grid.modes: unknown {bad} (known: {list(MODES)})")
    dur, start = float(grid["duration_s"]), float(grid["outage_start_s"])
    for L in grid["outages_s"]:
        if not (isinstance(L, (int, float)) and L > 0) or start + L > dur:
            raise NavGridError(
                f"grid.outages_s: an outage of {L} s starting at {start:g} s does not fit in duration_s = {dur:g}"
            )
    return grid


def _dataset(grid: dict, maneuver: str, path: Path) -> Path:
    from auvsim.data.config import load_preset
    from auvsim.data.generate import generate

    cfg = load_preset(grid.get("preset", "quick"))
    cfg["dataset"].update(
        trajectories=int(grid["vehicles"]),
        batch_size=int(grid["vehicles"]),
        duration_s=float(grid["duration_s"]),
        seed=int(grid.get("seed", 0)),
    )
    cfg["mission"]["maneuvers"] = [maneuver]
    if "imu" in grid:
        cfg["imu"] = {"preset": grid["imu"]}
    cfg.setdefault("dvl", {}).pop("outages", None)
    generate(cfg, path, progress=False)
    return path


def _estimators(specs) -> dict:
    out = {"zero": ZeroPredictor(), "ls4": LeastSquares(4)}
    for spec in specs:
        est = load_estimator(spec)
        check_label(est, str(spec), "vdot_b")
        out[getattr(est, "name", str(spec))] = est
    return out


def run_scenario(args) -> list[dict]:
    """All outages x modes x estimators on one trajectory (a worker's unit)."""
    grid, path, tid, scenario, est_specs = args
    from auvsim.data.reader import open_dataset

    with open_dataset(path) as ds:
        cfg, traj = ds.config, ds.load(tid)
    nc = nav_config(cfg)
    ests = _estimators(est_specs)
    tr = traj["truth"]
    v_true = frames.apply(frames.quat_to_rotmat(tr["q_nb"]), tr["v_b_mps"])
    truth_label = traj["dvl"]["vdot_b_mps2"]
    start = float(grid["outage_start_s"])
    rows = []
    for L in grid["outages_s"]:
        end = start + float(L)
        runs = [("ins_only", "none", None, None)]
        for mode in [m for m in grid.get("modes", MODES) if m != "ins_only"]:
            runs.append((mode, "truth", None, truth_label))
            for name in grid.get("estimators", ["zero", "ls4"]) + [n for n in ests if n not in ("zero", "ls4")]:
                if name == "truth":
                    continue
                if name not in ests:
                    raise NavGridError(f"grid.estimators: unknown {name!r} (known: truth, {', '.join(ests)})")
                runs.append((mode, name, ests[name].predict, None))
        for mode, name, est, lab in runs:
            # each estimator gets the window length it was built for (CNN-LSTM: its training window)
            win = int(getattr(ests.get(name), "window", None) or grid.get("window", 4))
            r = run_filter(
                traj, nc, outage=(start, end), mode=mode, estimator=est, label_truth=lab, window=win, stop_s=end + 0.5
            )
            t = r["time_s"]
            kt = np.clip(np.searchsorted(tr["time_s"], t), 0, len(tr["time_s"]) - 1)
            e = r["pos_ned_m"] - tr["pos_ned_m"][kt]
            eh = np.hypot(e[:, 0], e[:, 1])
            half = 0.5 * float(np.median(np.diff(t)))
            # the last sample before the first DVL ping after the outage (a ping stamped `end` is
            # processed once the IMU reaches it, and corrects position through P's correlations)
            k0, k1 = np.searchsorted(t, start - half), np.searchsorted(t, end - half) - 1
            secs = np.r_[np.searchsorted(t, start + np.arange(0, float(L), 1.0) - half), k1]
            rows.append(
                {
                    "scenario": scenario,
                    "estimator": name,
                    "nav_mode": mode,
                    "outage_s": float(L),
                    "pos_error_start_m": float(eh[k0]),
                    "pos_error_end_m": float(eh[k1]),
                    "vertical_error_end_m": float(abs(e[k1, 2])),
                    "vel_error_end_mps": float(np.linalg.norm(r["vel_ned_mps"][k1] - v_true[kt[k1]])),
                    "growth_m": [float(x) for x in eh[secs]],
                }
            )
    return rows


def run_navigation_grid(grid: dict, est_specs, out: Path, workers: int = 1) -> list[dict]:
    t0 = time.perf_counter()
    check_grid(grid)
    _estimators(est_specs)  # refuse a bad spec before simulating
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as d:
        jobs = []
        for m in grid["maneuvers"]:
            p = _dataset(grid, m, Path(d) / f"{m}.h5")
            jobs += [(grid, p, f"{i:06d}", f"{m}/{i}", list(est_specs)) for i in range(int(grid["vehicles"]))]
        rows = []
        if workers > 1:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
                for r in pool.map(run_scenario, jobs):
                    rows += r
        else:
            with console.progress(total=len(jobs), desc="navigation", unit="scenarios") as bar:
                for job in jobs:
                    rows += run_scenario(job)
                    bar.update()
    wall = time.perf_counter() - t0
    (out / "results.json").write_text(jsonio.dumps({"grid": grid, "wall_s": wall, "rows": rows}, indent=2))
    figure(rows, out / "position_error.png")
    (out / "report.md").write_text(report(rows, grid, wall, est_specs))
    return rows


def summary(rows) -> tuple[list, list, dict]:
    """(methods, lengths, {(method, L): mean end error}) with method = 'mode / estimator'."""
    methods = list(dict.fromkeys(f"{r['nav_mode']} / {r['estimator']}" for r in rows))
    lengths = sorted({r["outage_s"] for r in rows})
    mean = {
        (m, L): float(
            np.mean(
                [
                    r["pos_error_end_m"]
                    for r in rows
                    if f"{r['nav_mode']} / {r['estimator']}" == m and r["outage_s"] == L
                ]
            )
        )
        for m in methods
        for L in lengths
    }
    return methods, lengths, mean


def figure(rows, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods, lengths, _ = summary(rows)
    colours = plt.get_cmap("tab20")
    fig, ax = plt.subplots(1, len(lengths), figsize=(5 * len(lengths) + 2, 4), squeeze=False)
    for i, L in enumerate(lengths):
        for k, m in enumerate(methods):
            g = np.array(
                [r["growth_m"] for r in rows if f"{r['nav_mode']} / {r['estimator']}" == m and r["outage_s"] == L]
            )
            ax[0, i].plot(
                np.arange(g.shape[1]), g.mean(axis=0), ["-", "--", "-.", ":"][k % 4], color=colours(k % 20), label=m
            )
        ax[0, i].set(
            xlabel="time in outage [s]", ylabel="horizontal position error [m] (mean)", title=f"{L:g} s DVL outage"
        )
    ax[0, -1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return fig


def report(rows, grid, wall, est_specs) -> str:
    methods, lengths, mean = summary(rows)
    head = "| mode / estimator | " + " | ".join(f"{L:g} s" for L in lengths) + " |"
    lines = [
        f"# Navigation stress test\n\nGrid `{grid.get('name', 'navigation')}`, seed {grid.get('seed', 0)}, preset "
        f"`{grid.get('preset', 'quick')}`, IMU `{grid.get('imu', 'preset default')}`, {grid['vehicles']} vehicles per "
        f"maneuver ({', '.join(grid['maneuvers'])}), outages from {grid['outage_start_s']:g} s; {wall:.0f} s wall.\n",
        f"Reproduce: `auvsim stress --grid {grid.get('name', 'navigation')} --out OUT --workers 2"
        f"{''.join(f' --estimator {s}' for s in est_specs)}` (results.json holds the grid).\n",
        "Horizontal position error at the end of the outage [m], mean over scenarios "
        "(the error at the outage start is in results.json as pos_error_start_m):\n",
        head,
        "| --- |" + " --- |" * len(lengths),
    ]
    for m in methods:
        lines.append(f"| {m} | " + " | ".join(f"{mean[(m, L)]:.2f}" for L in lengths) + " |")
    lines += ["", "![position error](position_error.png)", ""]
    return "\n".join(lines)
