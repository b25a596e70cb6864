"""The navigation grid over seeds: is bridging ever worse than INS alone, and what each part of the
bridge changes; the accel update in normal operation against INS/DVL.

    python -m experiments.navigation_seeds run --out out/nav_seeds --seeds 0 1 2 \
        --estimator out/seeds/s0/hybrid/model.pt [--variants default no_fallback linear_sigma]
    python -m experiments.navigation_seeds report --out out/nav_seeds --write docs/navigation/seeds.md

`run` runs `auvsim stress --grid navigation` once per seed and per variant of the bridge (VARIANTS:
the default, with each estimator's rollout σ calibrated on each maneuver flown alone and binned by
the velocity spread of the last 30 pings before the outage, the fallback to the held velocity and
the bridge as a change since the outage start against a clone of the filter's state there; with
the σ calibrated on 2 vehicles per maneuver, as many as the scenarios fly (the default before); with
the σ calibrated on random missions and binned by the last window's amplitude, an earlier default;
with 5 velocity-spread bins instead of 3; with the rollout σ pooled; without the fallback; without the clone; with the σ growing by the
acceleration RMSE per second and no fallback, the bridge of an earlier round; with every estimate
applied at its ping, with no lag; with the bridged velocities counted as independent), with the outages of 5, 30
and 120 s over 260 s trajectories (the default grid's 300 s outage left out to fit the grids in
half an hour on 2 cores), into OUT/sS/VARIANT/. `report` reads them: per variant, navigation
mode and estimator, in how many (maneuver, IMU grade, outage) cells the mean end error over
seeds exceeds INS alone's and by how much at worst, and the MEMS grade's 120 s end error against
INS alone's (sums over maneuvers); then normal operation (the accel update against INS/DVL,
position and velocity RMSE per maneuver and grade).
"""

from __future__ import annotations

import collections
import json
import sys
from pathlib import Path

import numpy as np

from auvsim.stress.navigation_report import nees_table
from experiments.navigation_grids import BEYOND_SE, mean_se, results, run_grids
from experiments.navigation_grids import main as main_cli

#: variant folder -> (the grid overrides, what it is)
VARIANTS = {
    "default": (
        [],
        "each estimator's rollout σ calibrated on each maneuver flown alone and binned by the velocity spread of "
        "the last 30 pings, the fallback to the held velocity, correlated counting, the clone (the default)",
    ),
    "amplitude": (
        ["calibration_per_maneuver=false", "rollout_regime_pings=0"],
        "the rollout σ calibrated on random missions mixing the maneuvers and binned by the last window's "
        "amplitude (the default before docs/navigation/recursive.md; here on the default's vehicles per maneuver)",
    ),
    "few_calibration": (
        ["calibration_vehicles=2"],
        "the rollout σ calibrated on 2 vehicles per maneuver, as many as the scenarios fly (the default before)",
    ),
    "bins_5": (
        ["rollout_bins=5"],
        "the rollout σ in 5 velocity-spread bins instead of 3",
    ),
    "pooled": (
        ["rollout_bins=1"],
        "the rollout σ pooled over all starts, not by the velocity spread before the outage",
    ),
    "no_fallback": (["bridge_fallback=false"], "rollout σ without the fallback to the held velocity"),
    "linear_sigma": (
        ["rollout_sigma=false", "bridge_fallback=false"],
        "σ growing by the acceleration RMSE per second, no fallback (the bridge before rollout σ)",
    ),
    "no_clone": (
        ["bridge_clone=false"],
        "the bridge as an absolute velocity (the filter's own at the outage start plus the integral), no clone",
    ),
    "unaligned": (
        ["align_estimates=false"],
        "each estimate applied as the vdot_b of its ping, not of the time it holds (navigation.timing)",
    ),
    "mixed": (
        ['maneuvers=["mixed"]', "vehicles=4"],
        "random missions mixing every maneuver of a default mission segment after segment (speed changes, "
        "dives and climbs included) instead of one maneuver at one speed per trajectory, 4 vehicles per IMU "
        "grade, the rollout σ calibrated on the same kind of missions",
    ),
    "independent": (
        ["bridge_correlated=false", "rollout_sigma=false", "bridge_fallback=false"],
        "as linear_sigma with the bridged velocities counted as independent",
    ),
}
#: variants that change normal operation only (the lag applies there, navigation.filter): their
#: outages are the default's, so the report gives them no outage table
NORMAL_OPERATION_ONLY = ("unaligned",)
#: variants whose bridge σ calibrations the report compares: their σ against the errors, and the NEES
STATED_SIGMA = ("default", "few_calibration", "bins_5", "amplitude", "mixed")
OVERRIDES = ["outages_s=[5.0, 30.0, 120.0]", "duration_s=260.0"]
ESTIMATORS = ("truth", "zero", "ls4")  # then the --estimator ones, in the order the records name them


def run(out: Path, seeds, variants=tuple(VARIANTS), estimators=()) -> None:
    run_grids(out, seeds, VARIANTS, variants, OVERRIDES, estimators)


def _estimators(rows) -> list[str]:
    named = dict.fromkeys(r["estimator"] for r in rows if r["estimator"] not in ("none", *ESTIMATORS))
    return [*ESTIMATORS, *named]


def _rows(out: Path, variant: str) -> tuple[list, list]:
    found = results(out, variant)
    rows = [dict(r, seed=seed) for seed, data in found for r in data["rows"]]
    return rows, [out / seed / variant / "results.json" for seed, _ in found]


def _cells(rows) -> dict:
    cell = collections.defaultdict(list)
    for r in rows:
        cell[(r["scenario"].split("/")[0], r["imu_grade"], r["outage_s"], r["nav_mode"], r["estimator"])].append(r)
    return cell


def _mean(rs, key):
    return float(np.mean([r[key] for r in rs]))


def paired(mode_rows, ins_rows) -> np.ndarray:
    """pos_error_end_m of a cell's mode minus INS alone's [m], rows matched by seed and scenario (the
    same IMU and DVL data in both, so the pairing removes the scenario's own spread)."""
    ins = {(r.get("seed"), r["scenario"]): r["pos_error_end_m"] for r in ins_rows}
    return np.array([r["pos_error_end_m"] - ins[(r.get("seed"), r["scenario"])] for r in mode_rows])


def beyond_noise(mode_rows, ins_rows) -> bool:
    """Whether a cell's mode ends worse than INS alone by more than BEYOND_SE standard errors of the
    paired differences (paired). Fewer than two pairs cannot be told from noise: False."""
    d = paired(mode_rows, ins_rows)
    if len(d) < 2:
        return False
    m, se = mean_se(d)
    return bool(m > BEYOND_SE * se)


def outage_table(rows) -> list[str]:
    cell = _cells(rows)
    cells = sorted({k[:3] for k in cell if k[2] > 0})
    where = []
    lines = [
        "| mode / estimator | cells worse than INS alone | of them beyond noise (paired, 2 s.e.) "
        "| worst (× INS alone) | the worst cell: paired excess [m], runs worse | largest excess [m] "
        "| MEMS, 120 s (× INS alone) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for mode in ("bridge", "accel_update"):
        for e in _estimators(rows):
            if not any(c + (mode, e) in cell for c in cells):
                continue
            ends = [
                (
                    _mean(cell[c + (mode, e)], "pos_error_end_m"),
                    _mean(cell[c + ("ins_only", "none")], "pos_error_end_m"),
                )
                for c in cells
            ]
            ratio = [a / b for a, b in ends]
            excess = max(0.0, *(a - b for a, b in ends))
            mems = [c for c in cells if c[1] == "consumer_mems" and c[2] == 120]
            r120 = sum(_mean(cell[c + (mode, e)], "pos_error_end_m") for c in mems) / sum(
                _mean(cell[c + ("ins_only", "none")], "pos_error_end_m") for c in mems
            )
            worse = [c for c, r in zip(cells, ratio) if r > 1]
            sure = [c for c in worse if beyond_noise(cell[c + (mode, e)], cell[c + ("ins_only", "none")])]
            c = cells[int(np.argmax(ratio))]
            d = paired(cell[c + (mode, e)], cell[c + ("ins_only", "none")])
            m, se = mean_se(d)
            name = f"{c[0]} {c[1]} {c[2]:g} s: {m:+.3f} ± {se:.3f}, {int(np.sum(d > 0))} of {len(d)}"
            lines.append(
                f"| {mode} / {e} | {len(worse)} of {len(cells)} | {len(sure)} | {max(ratio):.2f} | {name} "
                f"| {excess:.2f} | {r120:.2f} |"
            )
            if mode == "bridge":
                where.append((e, worse))
    grades = sorted({c[1] for c in cells})
    lengths = sorted({c[2] for c in cells})
    lines += [
        "",
        "Where the bridge is worse than INS alone: the cells above by IMU grade and by outage length.",
        "",
        "| bridge / estimator | " + " | ".join(grades) + " | " + " | ".join(f"{L:g} s" for L in lengths) + " |",
        "| --- |" + " --- |" * (len(grades) + len(lengths)),
    ]
    for e, worse in where:
        by_grade = [str(sum(c[1] == g for c in worse)) for g in grades]
        by_length = [str(sum(c[2] == L for c in worse)) for L in lengths]
        lines.append(f"| {e} | " + " | ".join(by_grade + by_length) + " |")
    return lines + ["", *ratio_table(cell, cells)]


def ratio_table(cell: dict, cells: list) -> list[str]:
    """The bridge's end error over INS alone's per IMU grade and outage length, each a ratio of sums over
    the maneuvers of the cells' means over seeds (the MEMS 120 s column of the table above, for every
    grade and length)."""
    cols = sorted({c[1:] for c in cells})
    ests = list(dict.fromkeys(k[4] for k in cell if k[3] == "bridge"))

    def total(grade, L, mode, e):
        return sum(_mean(cell[c + (mode, e)], "pos_error_end_m") for c in cells if c[1:] == (grade, L))

    lines = [
        "The bridge's end error against INS alone's (× INS alone: sums over the maneuvers) by IMU grade and "
        "outage length:",
        "",
        "| bridge / estimator | " + " | ".join(f"{g}, {L:g} s" for g, L in cols) + " |",
        "| --- |" + " --- |" * len(cols),
        "| INS alone [m] | " + " | ".join(f"{total(g, L, 'ins_only', 'none'):.2f}" for g, L in cols) + " |",
    ]
    for e in ests:
        ratios = [total(g, L, "bridge", e) / total(g, L, "ins_only", "none") for g, L in cols]
        lines.append(f"| {e} | " + " | ".join(f"{r:.3f}" for r in ratios) + " |")
    maneuvers = sorted({c[0] for c in cells})
    if len(maneuvers) < 2:
        return lines
    # the same per maneuver, summed over the IMU grades
    cols = [(m, L) for m in maneuvers for L in sorted({c[2] for c in cells})]

    def by_maneuver(m, L, mode, e):
        return sum(_mean(cell[c + (mode, e)], "pos_error_end_m") for c in cells if (c[0], c[2]) == (m, L))

    lines += [
        "",
        "The same per maneuver (× INS alone: sums over the IMU grades):",
        "",
        "| bridge / estimator | " + " | ".join(f"{m}, {L:g} s" for m, L in cols) + " |",
        "| --- |" + " --- |" * len(cols),
    ]
    for e in ests:
        ratios = [by_maneuver(m, L, "bridge", e) / by_maneuver(m, L, "ins_only", "none") for m, L in cols]
        lines.append(f"| {e} | " + " | ".join(f"{r:.3f}" for r in ratios) + " |")
    return lines


def normal_table(rows) -> list[str]:
    cell = _cells(rows)
    ests = _estimators(rows)
    named = ests[len(ESTIMATORS) :]
    lines = [
        "| maneuver | IMU grade | INS/DVL position RMSE [m] | accel update: "
        + " | ".join(["truth", "zero", "least squares", *named])
        + " | INS/DVL velocity RMSE [m/s] | "
        + " | ".join(["truth", "least squares", *named])
        + " |",
        "| --- | --- | --- |" + " --- |" * (2 * len(ests) - 1 + 1),
    ]
    for m in sorted(
        {k[0] for k in cell},
        key=lambda x: (
            ("straight", "figure_eight", "zigzag").index(x) if x in ("straight", "figure_eight", "zigzag") else 9
        ),
    ):
        for g in sorted({k[1] for k in cell}):
            base = cell[(m, g, 0.0, "dvl_aided", "none")]
            if not base:
                continue
            bp, bv = _mean(base, "pos_rmse_m"), _mean(base, "vel_rmse_mps")
            pos = [f"{_mean(cell[(m, g, 0.0, 'accel_update', e)], 'pos_rmse_m') / bp - 1:+.1%}" for e in ests]
            vel = [
                f"{_mean(cell[(m, g, 0.0, 'accel_update', e)], 'vel_rmse_mps') / bv - 1:+.1%}"
                for e in ("truth", "ls4", *named)
            ]
            lines.append(f"| {m} | {g} | {bp:.3f} | " + " | ".join(pos) + f" | {bv:.4f} | " + " | ".join(vel) + " |")
    return lines


def z2_table(rows, stat=np.mean) -> list[str]:
    """Markdown lines: the mean (or another `stat`) bridge_z2 (navigation.scoring: the bridged velocities'
    squared error over their stated σ², per axis; 1 where σ is right) per bridge estimator, maneuver and
    outage length over a variant's runs (all grades); none where no record carries it (older runs)."""
    rs = [r for r in rows if r["nav_mode"] == "bridge" and r.get("bridge_z2") is not None]
    if not rs:
        return []
    cols = sorted({(r["scenario"].split("/")[0], r["outage_s"]) for r in rs})
    lines = [
        "| bridge / estimator | " + " | ".join(f"{m}, {L:g} s" for m, L in cols) + " |",
        "| --- |" + " --- |" * len(cols),
    ]
    for e in _estimators(rs):
        mine = [r for r in rs if r["estimator"] == e]
        cells = [[r["bridge_z2"] for r in mine if (r["scenario"].split("/")[0], r["outage_s"]) == c] for c in cols]
        lines.append(f"| {e} | " + " | ".join(f"{stat(v):.2f}" if v else "" for v in cells) + " |")
    return lines


def timing_table(out: Path) -> list[str]:
    """Per estimator: its calibrated lag [s] and accel-update σ [m/s²], mean over the seeds' results.json,
    in the default variant and the unaligned one (where run)."""
    got = {}
    for v in ("default", "unaligned"):
        files = _rows(out, v)[1]
        data = [json.loads(p.read_text()) for p in files]
        if data:
            got[v] = data
    if not got:
        return []
    names = list(dict.fromkeys(n for ds in got.values() for d in ds for n in d.get("calibrated_sigma_mps2", {})))
    head = "| estimator | " + " | ".join(f"{v}: lag [s] | {v}: σ [m/s²]" for v in got) + " |"
    lines = [head, "| --- |" + " --- |" * (2 * len(got))]
    for n in names:
        cells = []
        for ds in got.values():
            timed = [d.get("calibrated_timing", {}).get(n) for d in ds]
            lags = [x["lag_s"] for x in timed if x]
            sig = [x["sigma_mps2"] if x else d["calibrated_sigma_mps2"][n] for x, d in zip(timed, ds)]
            cells += [f"{np.mean(lags):.2f}" if lags else "none", f"{np.mean(sig):.4f}"]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return lines


def commands(out: Path) -> list[str]:
    """The `run` commands that made the runs under `out`: one per set of seeds, with its variants
    and the estimators the runs' results.json name."""
    by_seeds, specs = collections.defaultdict(list), []
    for v in VARIANTS:
        files = _rows(out, v)[1]
        if files:
            by_seeds[tuple(sorted(int(p.parent.parent.name[1:]) for p in files))].append(v)
        for p in files:
            specs += [e for e in json.loads(p.read_text()).get("estimators", []) if e not in specs]
    est = "".join(f" --estimator {e}" for e in specs)
    return [
        f"python -m experiments.navigation_seeds run --out OUT --seeds {' '.join(map(str, seeds))} "
        f"--variants {' '.join(vs)}{est}"
        for seeds, vs in by_seeds.items()
    ]


def report(out: Path, write=None) -> str:
    """The report of the runs under `out`; `write`: the path its first lines name as written (default
    docs/navigation/seeds.md)."""
    write = write or "docs/navigation/seeds.md"
    read = [str(p.parent.relative_to(out)) for v in VARIANTS for p in _rows(out, v)[1]]
    text = [
        "# Navigation grid over seeds: bridging against INS alone, and the accel update in normal operation\n",
        "Made by "
        + ", ".join(f"`{c}`" for c in commands(out))
        + f" and `python -m experiments.navigation_seeds report --out OUT --write {write}`: "
        "the navigation grid "
        "(auvsim/stress/grids/navigation.toml: 3 IMU grades, 3 maneuvers, 2 vehicles each, a heading reference) "
        "with outages of 5, 30 and 120 s over 260 s, once per seed and variant. `hybrid`: the main "
        "job's fine-tuned hybrid of seed 0 as recorded (its linear filter and correction fitted to Snapir's DVL, "
        "which leads its labels by about 1.45 s), applied to the grid's synthetic vehicle. Means over seeds per "
        "(maneuver, IMU grade, outage) cell.\n",
        f"Runs read: {', '.join(read)}.\n",
    ]
    if any(r["estimator"].startswith("current") for v in VARIANTS for r in _rows(out, v)[0]):
        text[1] = text[1].rstrip("\n") + (
            " `currentN`: the current-and-sideslip model over N pings (auvsim/estimation/current_model.py; "
            "a bridge estimate only: it answers 0 without the filter's IMU context, so in normal operation it "
            "is the zero predictor).\n"
        )
    for v, (_, title) in VARIANTS.items():
        rows, files = _rows(out, v)
        if rows and v not in NORMAL_OPERATION_ONLY:
            text += [f"## DVL outages, {v}: {title} ({len(files)} seeds)\n", *outage_table(rows), ""]
    for v in STATED_SIGMA:
        z2 = z2_table(_rows(out, v)[0])
        if z2:
            text += [
                f"## The bridge's σ against its errors, {v}\n",
                "Each bridge update's error (its bridged velocity change against the true one since the "
                "first outage ping) squared over its stated σ(τ)² per axis, before the √n of correlated "
                "counting (navigation.scoring.bridge_z2), mean over the updates of a run and over the "
                "runs (seeds, vehicles, IMU grades): 1 where σ is the errors' RMS, above 1 where the "
                "bridge claims more than it knows.\n",
                *z2,
                "",
                "The medians over the runs (far below the means where a few runs carry them):\n",
                *z2_table(_rows(out, v)[0], np.median),
                "",
            ]
    timing = timing_table(out)
    if timing:
        text += [
            "## When each estimate holds (calibrated per seed on the grid's calibration set)\n",
            "The lag behind its window's newest DVL sample at which an estimator's vdot_b best matches the "
            "true vdot_b (navigation.timing), and its RMSE there: the σ of its accel update in normal "
            "operation. `unaligned`: each estimate taken as the vdot_b of its ping, its RMSE against that "
            "(in both, the σ of its accel update in an outage, where its windows hold its own output). "
            "Means over seeds.\n",
            *timing,
            "",
        ]
    for v in ("default", *NORMAL_OPERATION_ONLY, "mixed"):
        rows, files = _rows(out, v)
        if rows:
            text += [
                f"## Normal operation, {v} ({len(files)} seeds): the accel update against INS/DVL\n",
                "The first 120 s with the DVL working, the filter started 0.2 m/s and 1 deg in heading off; "
                "position and velocity RMSE, the accel update's as a change against INS/DVL's.\n",
                *normal_table(rows),
                "",
            ]
    for v in STATED_SIGMA:
        rows, files = _rows(out, v)
        if not rows:
            continue
        text += [
            f"## Consistency ({len(files)} seeds, {v} variant): NEES at the end of each run\n",
            "Each estimator with its own stated σ (its calibrated RMSE for the accel update, in normal "
            "operation at the time its estimate holds; its rollout σ for the bridge and the accel update in an "
            "outage). Above the bounds: the filter claims more "
            "than it knows; below: less.\n",
            *nees_table(rows, ["none", *_estimators(rows)]),
            "",
        ]
    return "\n".join(text)


def main(argv=None) -> int:
    return main_cli(argv, __doc__, VARIANTS, run, report, flag="variants")


if __name__ == "__main__":
    sys.exit(main())
