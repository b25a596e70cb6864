"""What limits INS/DVL in normal operation, and what an accel update can add to it.

    python -m experiments.navigation_information run --out out/nav_info --seeds 0 1 2 \
        --estimator out/seeds/s0/hybrid/model.pt
    python -m experiments.navigation_information report --out out/nav_info \
        --write docs/navigation/information.md

`run` runs the navigation grid's normal operation (`auvsim stress --grid navigation`: the first
120 s with the DVL working, the filter started 0.2 m/s and 1 deg in heading off, 3 IMU grades x 3
maneuvers x 2 vehicles) once per seed and per condition (CONDITIONS): the DVL's horizontal white
noise at half, once and twice the presets' 0.02 m/s, the filter tuned to it; and the presets'
noise with the filter's DVL σ stated three times too large (a conservatively tuned baseline); and
the presets' noise with the filter started 2 deg tilted as well (a tilt leaks gravity into the
horizontal acceleration, which an accel update measures directly: a test of faster convergence,
also reported as each run's convergence time). The
grid's one short outage is needed by its layout and not reported. `report` gives, per condition,
INS/DVL's position RMSE and each estimator's accel update as a change against it: mean and
standard error over the paired runs (same seed, scenario and IMU grade).

The question it answers: if INS/DVL's position error is set by the DVL's own noise, an
acceleration computed from those DVL velocities carries no information the filter lacks, while an
independent one (the true acceleration) does. `run` also writes each maneuver's turn rate and each
IMU grade's sample noise (write_information_inputs), from which the report predicts the most any
accel update of a given σ can change position RMSE (predicted_change) beside what it measured.
"""

from __future__ import annotations

import collections
import sys
from pathlib import Path

import numpy as np

from auvsim.stress.navigation import CONVERGED_MPS
from experiments.navigation_grids import BEYOND_SE, mean_se, results, run_grids
from experiments.navigation_grids import main as main_cli

#: condition folder -> (grid overrides, what it is)
CONDITIONS = {
    "noise_0.01": (["dvl_noise_mps=0.01"], "DVL noise 0.01 m/s, the filter tuned to it"),
    "noise_0.02": ([], "DVL noise 0.02 m/s (the presets'), the filter tuned to it"),
    "noise_0.04": (["dvl_noise_mps=0.04"], "DVL noise 0.04 m/s, the filter tuned to it"),
    "sigma_x3": (["dvl_sigma_scale=3"], "DVL noise 0.02 m/s, the filter's DVL σ stated 3 times that"),
    "tilt_2": (
        ["initial_tilt_error_deg=2"],
        "DVL noise 0.02 m/s, the filter started 2 deg tilted about north and about east as well",
    ),
}
#: normal operation only: a 5 s outage the grid needs, INS alone in it, trajectories cut at 130 s
OVERRIDES = ["outages_s=[5.0]", "duration_s=130.0", 'modes=["ins_only"]']
ESTIMATORS = ("truth", "zero", "ls4")


def run(out: Path, seeds, conditions=tuple(CONDITIONS), estimators=()) -> None:
    run_grids(out, seeds, CONDITIONS, conditions, OVERRIDES, estimators)
    write_information_inputs(out)


#: what predicted_change needs beside the records, written by `run` (write_information_inputs)
INPUTS = "information_inputs.json"


def write_information_inputs(out: Path, vehicles: int = 2) -> dict:
    """OUT/information_inputs.json: each maneuver's RMS body angular rate |ω_b| [rad/s] and body
    speed |v_b| [m/s] (FRD) over the normal operation (the grid's preset, seed 0, `vehicles`
    trajectories of the grid's first 120 s) and each IMU grade's white noise per sample as the filter
    states it (navigation.tuning.nav_config: accelerometer [m/s²], gyro [rad/s]): what
    predicted_change needs."""
    import json
    import tempfile

    from auvsim.data.config import build_config, load_preset
    from auvsim.data.reader import open_dataset
    from auvsim.navigation.tuning import nav_config
    from auvsim.stress.grid import raw_grid
    from auvsim.stress.navigation import _dataset, check_grid, imu_grades

    grid = check_grid(raw_grid("navigation"))
    start = float(grid["outage_start_s"])
    rates, speeds, imu = {}, {}, {}
    with tempfile.TemporaryDirectory() as d:
        for m in grid["maneuvers"]:
            p = _dataset(grid, [m], "tactical", Path(d) / f"{m}.h5", vehicles, start, 0)
            with open_dataset(p) as ds:
                w = np.concatenate([ds.load(t)["truth"]["w_b_radps"] for t in ds.trajectories()])
                v = np.concatenate([ds.load(t)["truth"]["v_b_mps"] for t in ds.trajectories()])
            rates[m] = float(np.sqrt(np.mean(np.sum(w**2, axis=1))))
            speeds[m] = float(np.sqrt(np.mean(np.sum(v**2, axis=1))))
    for g in imu_grades(grid):
        raw = load_preset(grid.get("preset", "quick"))
        raw["imu"] = {"preset": g}
        nc = nav_config(build_config(raw))
        imu[g] = {"accel_noise_mps2": nc.accel_noise, "gyro_noise_radps": nc.gyro_noise}
    inputs = {"turn_rate_rms_radps": rates, "speed_rms_mps": speeds, "imu_sample_sigma": imu}
    (out / INPUTS).write_text(json.dumps(inputs, indent=1))
    return inputs


def predicted_change(turn_rate: float, sigma_v: float, sigma_a: float) -> float:
    """The change of position RMSE [%] an accel update of total σ sigma_a [m/s²] would bring, were
    the error the DVL's white velocity noise sigma_v [m/s per horizontal axis] integrated and the
    update's errors independent of it: its information on the horizontal velocity enters through
    the term ω × v_b of vdot_b = f_b + C_bnᵀ g − ω × v_b, so per ping it measures v_b with σ
    sigma_a / |ω| beside the DVL's sigma_v, and the velocity error's σ falls by
    1 / sqrt(1 + (|ω| sigma_v / sigma_a)²). A straight run (ω = 0) gains nothing."""
    return 100.0 * (1.0 / np.sqrt(1.0 + (turn_rate * sigma_v / sigma_a) ** 2) - 1.0)


def _normal(out: Path, condition: str) -> tuple[list, list]:
    """The normal-operation records of every seed's run of a condition (each with its seed), the seeds."""
    found = results(out, condition)
    rows = [dict(r, seed=seed) for seed, data in found for r in data["rows"] if r["outage_s"] == 0.0]
    return rows, [seed for seed, _ in found]


def _runs(out: Path, condition: str) -> tuple[dict, list]:
    """{(seed, scenario, grade, estimator): pos_rmse_m} of normal operation ('none': INS/DVL), the seeds."""
    rows, seeds = _normal(out, condition)
    return {(r["seed"], r["scenario"], r["imu_grade"], r["estimator"]): r["pos_rmse_m"] for r in rows}, seeds


def table(runs: dict) -> list[str]:
    """Markdown rows: per maneuver and grade, INS/DVL's position RMSE and each estimator's change."""
    names, cells = _names(runs), _changes(runs)
    rows = [
        "| maneuver | IMU grade | runs | INS/DVL position RMSE [m] | " + " | ".join(names) + " |",
        "| --- | --- | --- | --- | " + " | ".join("---" for _ in names) + " |",
    ]
    for (man, grade), c in sorted(cells.items()):
        parts = []
        for n in names:
            d = c.get(n, [])
            m, se = mean_se(d)
            parts.append(f"{m:+.1f} ± {se:.1f} %" if len(d) else "")
        rows.append(f"| {man} | {grade} | {len(c['none'])} | {np.mean(c['none']):.3f} | " + " | ".join(parts) + " |")
    return rows


def _changes(runs: dict) -> dict:
    """{(maneuver, grade): {estimator: [% change of each run against its INS/DVL run]}}, and under
    'none' the INS/DVL RMSEs [m]."""
    cells = collections.defaultdict(lambda: collections.defaultdict(list))
    for (seed, scen, grade, est), v in runs.items():
        base = runs.get((seed, scen, grade, "none"))
        key = (scen.split("/")[0], grade)
        if est == "none":
            cells[key]["none"].append(v)
        elif base:
            cells[key][est].append(100.0 * (v / base - 1.0))
    return cells


def _names(runs: dict) -> list[str]:
    return [*ESTIMATORS, *dict.fromkeys(k[3] for k in runs if k[3] not in ("none", *ESTIMATORS))]


def summary(out: Path) -> list[str]:
    """Markdown rows: per condition and estimator, the cells where its accel update is better or worse
    than INS/DVL beyond noise (mean change beyond BEYOND_SE standard errors)."""
    rows = []
    for c, (_, title) in CONDITIONS.items():
        runs, _ = _runs(out, c)
        if not runs:
            continue
        cells = _changes(runs)
        for n in _names(runs):
            better, worse = [], []
            for key, cell in sorted(cells.items()):
                m, se = mean_se(cell.get(n, []))  # fewer than two runs: se NaN, neither
                if m < -BEYOND_SE * se:
                    better.append(f"{key[0]} {key[1]} {m:+.1f} %")
                elif m > BEYOND_SE * se:
                    worse.append(f"{key[0]} {key[1]} {m:+.1f} %")
            rows.append(
                f"| {c} | {n} | {len(better)}: {', '.join(better) or '-'} | {len(worse)}: {', '.join(worse) or '-'} |"
            )
    return rows


def scaling(out: Path) -> list[str]:
    """Markdown rows: INS/DVL's position RMSE per IMU grade (mean over maneuvers and runs) at each DVL
    noise, and its ratio to the one at the lowest noise."""
    noise = [c for c in CONDITIONS if c.startswith("noise_") and _runs(out, c)[0]]
    if len(noise) < 2:
        return []
    means = {}
    for c in noise:
        per = collections.defaultdict(list)
        for (_, _, grade, est), v in _runs(out, c)[0].items():
            if est == "none":
                per[grade].append(v)
        means[c] = {g: float(np.mean(v)) for g, v in per.items()}
    rows = ["| IMU grade | " + " | ".join(f"DVL noise {c[6:]} m/s" for c in noise) + " |"]
    rows.append("| --- | " + " | ".join("---" for _ in noise) + " |")
    for g in sorted(means[noise[0]]):
        lo = means[noise[0]][g]
        rows.append(f"| {g} | " + " | ".join(f"{means[c][g]:.3f} m ({means[c][g] / lo:.2f} x)" for c in noise) + " |")
    return rows


def convergence(out: Path) -> list[str]:
    """Markdown rows: per condition and IMU grade, the mean time until the velocity error stays below
    stress.navigation.CONVERGED_MPS [s] over the runs, INS/DVL and each estimator's accel update."""
    rows, names = [], None
    for c in CONDITIONS:
        per = collections.defaultdict(list)
        for r in _normal(out, c)[0]:
            per[(r["imu_grade"], r["estimator"])].append(r["convergence_s"])
        if not per:
            continue
        names = names or ["none", *ESTIMATORS, *sorted({e for _, e in per} - {"none", *ESTIMATORS})]
        for g in sorted({g for g, _ in per}):
            cells = [f"{np.mean(per[(g, n)]):.1f}" if per.get((g, n)) else "-" for n in names]
            rows.append(f"| {c} | {g} | " + " | ".join(cells) + " |")
    if not rows:
        return []
    head = ["INS/DVL" if n == "none" else n for n in names]
    return ["| condition | IMU grade | " + " | ".join(head) + " |", "| --- | --- |" + " --- |" * len(names), *rows]


#: the DVL's horizontal white noise [m/s] of the conditions predicted_table compares
NOISE = {"noise_0.01": 0.01, "noise_0.02": 0.02, "noise_0.04": 0.04}


def _sigmas(out: Path, condition: str) -> dict:
    """{(maneuver, grade, estimator): mean σ of its accel update in normal operation [m/s²]}."""
    per = collections.defaultdict(list)
    for r in _normal(out, condition)[0]:
        if r.get("estimator_sigma_mps2") is not None:
            per[(r["scenario"].split("/")[0], r["imu_grade"], r["estimator"])].append(r["estimator_sigma_mps2"])
    return {k: float(np.mean(v)) for k, v in per.items()}


def predicted_table(out: Path) -> list[str]:
    """Markdown rows: per DVL-noise condition, maneuver and IMU grade, predicted_change with each
    estimator's own σ (with the IMU sample's noise the update adds: accelerometer, gyro times the
    speed; NavConfig's figures) beside its measured change (mean ± standard error)."""
    import json

    path = out / INPUTS
    if not path.is_file():
        return []
    inputs = json.loads(path.read_text())
    names = None
    rows = []
    for c, sigma_v in NOISE.items():
        runs, _ = _runs(out, c)
        if not runs:
            continue
        names = names or _names(runs)
        cells, sig = _changes(runs), _sigmas(out, c)
        for (man, grade), cell in sorted(cells.items()):
            w, v = inputs["turn_rate_rms_radps"][man], inputs["speed_rms_mps"][man]
            imu = inputs["imu_sample_sigma"][grade]
            parts = []
            for n in names:
                if (man, grade, n) not in sig or not cell.get(n):
                    parts.append("")
                    continue
                total = np.sqrt(
                    sig[(man, grade, n)] ** 2 + imu["accel_noise_mps2"] ** 2 + (imu["gyro_noise_radps"] * v) ** 2
                )
                m, se = mean_se(cell[n])
                parts.append(f"{predicted_change(w, sigma_v, total):+.1f} % / {m:+.1f} ± {se:.1f} %")
            rows.append(f"| {c} | {man} | {grade} | {w:.3f} | " + " | ".join(parts) + " |")
    if not rows:
        return []
    return [
        "| condition | maneuver | IMU grade | RMS turn rate [rad/s] | " + " | ".join(names) + " |",
        "| --- | --- | --- | --- | " + " | ".join("---" for _ in names) + " |",
        *rows,
    ]


def report(out: Path, write=None) -> str:
    text = [
        "# What limits INS/DVL in normal operation, and what an accel update can add\n",
        "Made by `python -m experiments.navigation_information run --out OUT --seeds 0 1 2 --estimator "
        "out/seeds/s0/hybrid/model.pt` and `python -m experiments.navigation_information report --out OUT "
        "--write docs/navigation/information.md`: the navigation grid's normal operation (the first 120 s with "
        "the DVL working, the filter started 0.2 m/s and 1 deg in heading off, a heading reference; 3 IMU "
        "grades x 3 maneuvers x 2 vehicles per seed), once per condition. Each estimator's accel update is "
        "applied at the time its estimate holds, with its calibrated RMSE there as σ (the grid's default). "
        "Changes are in position RMSE against INS/DVL on the same run, mean ± standard error over the runs "
        "(negative: better). `truth`: the true vdot_b at each ping (σ 3 mm/s²), "
        "information independent of the DVL; `hybrid`: the main job's fine-tuned hybrid of seed 0.\n",
    ]
    scale = scaling(out)
    if scale:
        text += [
            "## INS/DVL's position error against the DVL's noise\n",
            "INS/DVL's position RMSE, mean over maneuvers and runs, and its ratio to the one at the lowest noise "
            "(a ratio equal to the noise's, 2 x and 4 x: the DVL's white noise, integrated, sets the error).\n",
            *scale,
            "",
        ]
    rows = summary(out)
    if rows:
        text += [
            f"## Beyond noise: cells where the accel update changes position RMSE by more than {BEYOND_SE:g} "
            "standard errors\n",
            "| condition | estimator | better | worse |",
            "| --- | --- | --- | --- |",
            *rows,
            "",
        ]
    pred = predicted_table(out)
    if pred:
        text += [
            "## What the measurement can carry: predicted against measured\n",
            "An accel update's information on the velocity enters through ω × v_b (vdot_b = f_b + C_bnᵀ g − "
            "ω × v_b): per ping it measures the horizontal velocity with σ_a / |ω| beside the DVL's σ_v, so where "
            "the DVL's white noise sets the error (the FOG grade above) position RMSE can fall at most by "
            "1 / sqrt(1 + (|ω| σ_v / σ_a)²) − 1, and not at all on a straight run; σ_a is the estimator's own σ "
            "with the IMU sample's noise the update adds (`predicted_change`; turn rates and IMU figures in "
            f"OUT/{INPUTS}). A DVL-based estimate's errors are not independent of the DVL's, so for it this is "
            "a bound. Each cell: predicted / measured.\n",
            *pred,
            "",
        ]
    conv = convergence(out)
    if conv:
        text += [
            "## Convergence: the time until the velocity error stays below "
            f"{CONVERGED_MPS:g} m/s [s], mean over maneuvers and runs\n",
            *conv,
            "",
        ]
    for c, (_, title) in CONDITIONS.items():
        runs, seeds = _runs(out, c)
        if runs:
            text += [f"## {title} ({len(seeds)} seeds)\n", *table(runs), ""]
    return "\n".join(text)


def main(argv=None) -> int:
    return main_cli(argv, __doc__, CONDITIONS, run, report)


if __name__ == "__main__":
    sys.exit(main())
