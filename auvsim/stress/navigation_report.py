"""The navigation grid's report: per IMU grade the end errors of the DVL outages with CEP50/CEP95 and
in % of the distance travelled, normal operation against INS/DVL, the estimators' sigmas, the NEES
with its 95 % bounds, and the figure of the horizontal error against time in outage
(auvsim.stress.navigation runs the grid; `python -m auvsim.stress.navigation_report DIR` writes
DIR/report.md and DIR/position_error.png again from DIR/results.json).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from auvsim.navigation.filter import CHI2_3DOF_999 as CHI2


def start_errors(grid: dict) -> str:
    """The normal-operation filter's start errors in words (stress.navigation.initial_errors)."""
    parts = [
        f"{grid.get('initial_velocity_error_mps', 0.2):g} m/s",
        f"{grid.get('initial_attitude_error_deg', 1.0):g} deg in heading",
    ]
    if grid.get("initial_tilt_error_deg", 0.0):
        parts.append(f"{grid['initial_tilt_error_deg']:g} deg in tilt about north and about east")
    return ", ".join(parts[:-1]) + " and " + parts[-1]


def _method(r: dict) -> str:
    return f"{r['nav_mode']} / {r['estimator']}"


def summary(rows, grade: str | None = None) -> tuple[list, list, dict]:
    """(methods, outage lengths, {(method, L): end errors [m] over scenarios}) for one IMU grade
    (all when None); method = 'mode / estimator'; outages only (normal operation left out)."""
    rows = [r for r in rows if r["outage_s"] > 0 and (grade is None or r["imu_grade"] == grade)]
    methods = list(dict.fromkeys(_method(r) for r in rows))
    lengths = sorted({r["outage_s"] for r in rows})
    errors = {
        (m, L): [r["pos_error_end_m"] for r in rows if _method(r) == m and r["outage_s"] == L]
        for m in methods
        for L in lengths
    }
    return methods, lengths, errors


def figure(rows, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grades = list(dict.fromkeys(r["imu_grade"] for r in rows))
    methods, lengths, _ = summary(rows)
    colours = plt.get_cmap("tab20")
    fig, ax = plt.subplots(len(grades), len(lengths), figsize=(5 * len(lengths) + 2, 3.6 * len(grades)), squeeze=False)
    for gi, grade in enumerate(grades):
        for i, L in enumerate(lengths):
            for k, m in enumerate(methods):
                g = np.array(
                    [r["growth_m"] for r in rows if _method(r) == m and r["outage_s"] == L and r["imu_grade"] == grade]
                )
                if len(g):
                    ax[gi, i].plot(
                        np.arange(g.shape[1]),
                        g.mean(axis=0),
                        ["-", "--", "-.", ":"][k % 4],
                        color=colours(k % 20),
                        label=m,
                    )
            ax[gi, i].set(
                xlabel="time in outage [s]",
                ylabel="horizontal position error [m] (mean)",
                title=f"{grade}: {L:g} s DVL outage",
            )
    ax[0, -1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return fig


def nees_bounds(n: int, dof: int = 6) -> tuple[float, float]:
    """Two-sided 95 % bounds of the mean of n NEES values of `dof` degrees of freedom."""
    from scipy.stats import chi2

    return float(chi2.ppf(0.025, dof * n) / n), float(chi2.ppf(0.975, dof * n) / n)


def nees_table(rows, estimators=None) -> list[str]:
    """Markdown lines: the mean position-velocity NEES at the end (6 degrees of freedom) per mode /
    estimator (rows; `estimators` gives their order, default as the records name them) and per IMU
    grade and outage length (columns; 0 s: normal operation) over the cell's runs, * where it leaves
    the two-sided 95 % bounds of a mean of that many independent χ²(6) values; each row's cells
    outside and the pseudo-measurements the gate refused in its runs. One cell holds one outage
    length, so its runs are distinct scenarios (and seeds), never one scenario's several outages."""
    groups = {}
    for r in rows:
        groups.setdefault((r["nav_mode"], r["estimator"], r["imu_grade"], r["outage_s"]), []).append(r)
    cols = sorted({(k[2], k[3]) for k in groups})
    names = estimators or list(dict.fromkeys(["none", *(r["estimator"] for r in rows)]))
    lines = [
        "| mode / estimator | " + " | ".join(f"{g}, {L:g} s" for g, L in cols) + " | outside the bounds | refused |",
        "| --- |" + " --- |" * (len(cols) + 2),
    ]
    for mode in ("ins_only", "dvl_aided", "bridge", "accel_update"):
        for e in names:
            cells = [groups.get((mode, e, g, L), []) for g, L in cols]
            if not any(cells):
                continue
            text, outside = [], 0
            for rs in cells:
                if not rs:
                    text.append("")
                    continue
                lo, hi = nees_bounds(len(rs))
                m = float(np.mean([r["nees_end"] for r in rs]))
                outside += not lo <= m <= hi
                text.append(f"{m:.1f}" + ("" if lo <= m <= hi else "*"))
            refused = sum(r.get("rejected", 0) for rs in cells for r in rs)
            lines.append(
                f"| {mode} / {e} | " + " | ".join(text) + f" | {outside} of {sum(map(bool, cells))} | {refused} |"
            )
    n = sorted({len(v) for v in groups.values()})
    lo, hi = nees_bounds(n[-1])
    return [*lines, "", f"Runs per cell: {', '.join(map(str, n))}; the bounds for {n[-1]} runs: {lo:.2f}-{hi:.2f}."]


def _overrides(grid: dict) -> str:
    """The --set options that turn the packaged grid of the same name into this one ('' if none)."""
    from auvsim.stress.grid import packaged_grids, raw_grid

    if grid.get("name") not in packaged_grids():
        return ""
    base = raw_grid(grid["name"])
    changed = [k for k in grid if base.get(k) != grid[k]] + [f"{k}" for k in base if k not in grid]
    return "".join(f" --set '{k}={json.dumps(grid[k])}'" for k in changed if k in grid)


def _heading_text(grid: dict, rows: list) -> str:
    """The heading reference as the records give its σ per IMU grade."""
    sigma = {r["imu_grade"]: r.get("heading_sigma_deg") for r in rows}
    if grid.get("heading_aid", True) is False or all(v is None for v in sigma.values()):
        return "no heading reference"
    sig = ", ".join(f"{g} {v:g} deg" for g, v in sigma.items() if v is not None)
    return f"a heading reference at {float(grid.get('heading_rate_hz', 1.0)):g} Hz ({sig}; navigation/aiding.py)"


def report(
    rows,
    grid,
    wall,
    est_specs,
    calibrated: dict | None = None,
    rollouts: dict | None = None,
    timing: dict | None = None,
) -> str:
    grades = list(dict.fromkeys(r["imu_grade"] for r in rows))
    gate = "off" if grid.get("innovation_gate") is False else f"on (NIS > {CHI2:g} refused)"
    lines = [
        f"# Navigation stress test\n\nGrid `{grid.get('name', 'navigation')}`, seed {grid.get('seed', 0)}, preset "
        f"`{grid.get('preset', 'quick')}`, IMU grades {', '.join(grades)}, {grid['vehicles']} vehicles per "
        f"maneuver ({', '.join(grid['maneuvers'])}), outages from {grid['outage_start_s']:g} s, consistency gate "
        f"{gate}, {_heading_text(grid, rows)}; {wall:.0f} s wall.\n",
        f"Reproduce: `auvsim stress --grid {grid.get('name', 'navigation')}{_overrides(grid)} --out OUT --workers 2"
        f"{''.join(f' --estimator {s}' for s in est_specs)}` (results.json holds the grid and every record).\n",
    ]
    if calibrated:
        sig = ", ".join(f"{k} {v:.4f}" for k, v in calibrated.items())
        use = (
            "its accel update's in an outage, and its bridge σ's growth per second"
            if grid.get("rollout_sigma", True) is False
            else "its accel update's in an outage, where the rollout's σ_a(τ) is not larger"
        )
        lines.append(
            f"Each estimator's σ ({use}) is its "
            f"vdot_b RMSE against the truth at the ping on a calibration set of the grid's vehicle and maneuvers, "
            f"another seed than the scenarios' [m/s²]: {sig}; truth 0.003.\n"
        )
    if timing:
        held = ", ".join(f"{k} {v['lag_s']:.2f} s ({v['sigma_mps2']:.4f} m/s²)" for k, v in timing.items())
        lines.append(
            "In normal operation each estimate is applied at the time it holds, the lag behind its window's newest "
            f"ping at which it best matches the truth on the same set, with its RMSE there (navigation/timing.py): {held}.\n"
        )
    if rollouts:
        taus = [k for k in next(iter(rollouts.values())) if k != "starts"]
        lines += [
            "Each estimator's bridge σ is its rollout error on the same calibration set (navigation/rollout.py: fed "
            f"its own output from {next(iter(rollouts.values()))['starts']} starts), the RMS body-velocity error "
            "of its bridge [m/s] at a time since the last measured ping before the outage:\n",
            "| estimator | " + " | ".join(f"{k} s" for k in taus) + " |",
            "| --- |" + " --- |" * len(taus),
        ]
        lines += [f"| {k} | " + " | ".join(f"{v[t]:.3f}" for t in taus) + " |" for k, v in rollouts.items()]
        lines.append("")
    for grade in grades:
        methods, lengths, err = summary(rows, grade)
        lines += [
            f"## {grade}: DVL outages\n",
            "Horizontal position error at the end of the outage [m]: mean over scenarios (CEP50 / CEP95), "
            "and the mean in % of the distance travelled in the outage.\n",
            "| mode / estimator | " + " | ".join(f"{L:g} s" for L in lengths) + " |",
            "| --- |" + " --- |" * len(lengths),
        ]
        for m in methods:
            cells = []
            for L in lengths:
                e = np.array(err[(m, L)])
                pct = [
                    r["pos_error_pct_dt"]
                    for r in rows
                    if _method(r) == m
                    and r["outage_s"] == L
                    and r["imu_grade"] == grade
                    and r["pos_error_pct_dt"] is not None
                ]
                cells.append(
                    f"{e.mean():.2f} ({np.percentile(e, 50):.2f} / {np.percentile(e, 95):.2f}), {np.mean(pct):.2f} %"
                )
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
        normal = [r for r in rows if r["outage_s"] == 0 and r["imu_grade"] == grade]
        if normal:
            base = {r["scenario"]: r for r in normal if r["nav_mode"] == "dvl_aided"}
            lines += [
                "",
                f"## {grade}: normal operation (0 to {grid['outage_start_s']:g} s, the filter started "
                f"{start_errors(grid)} off)\n",
                "| mode / estimator | horizontal position RMSE [m] | against dvl_aided | velocity RMSE [m/s] | "
                "converged after [s] (mean) |",
                "| --- | --- | --- | --- | --- |",
            ]
            for m in dict.fromkeys(_method(r) for r in normal):
                rs = [r for r in normal if _method(r) == m]
                gain = np.mean([r["pos_rmse_m"] / base[r["scenario"]]["pos_rmse_m"] - 1 for r in rs])
                lines.append(
                    f"| {m} | {np.mean([r['pos_rmse_m'] for r in rs]):.3f} | {100 * gain:+.1f} % | "
                    f"{np.mean([r['vel_rmse_mps'] for r in rs]):.4f} | "
                    f"{np.mean([r['convergence_s'] for r in rs]):.1f} |"
                )
        lines.append("")
    lines += [
        "## Consistency\n",
        "Position-velocity NEES at the end of each run (6 degrees of freedom), each estimator with its own stated "
        "σ, mean over the scenarios of each IMU grade and outage length (0 s: normal operation); * outside the "
        "two-sided 95 % bounds of that mean (above: the filter claims more than it knows; below: less):\n",
        *nees_table(rows),
    ]
    lines += ["", "![position error](position_error.png)", ""]
    return "\n".join(lines)


def rewrite_report(out: Path) -> str:
    """report.md and position_error.png of a finished grid run again from its results.json."""
    out = Path(out)
    data = json.loads((out / "results.json").read_text())
    figure(data["rows"], out / "position_error.png")
    text = report(
        data["rows"],
        data["grid"],
        data["wall_s"],
        data.get("estimators", []),
        data.get("calibrated_sigma_mps2"),
        data.get("rollout_sigma_mps"),
        data.get("calibrated_timing"),
    )
    (out / "report.md").write_text(text)
    return text


if __name__ == "__main__":  # python -m auvsim.stress.navigation_report DIR: the report again from results.json
    import sys

    print(rewrite_report(Path(sys.argv[1])))
