"""Does training for recursive use stop a learned bridge from compounding?

    python -m experiments.recursive_training run --out out/recursive --seeds 0 1 2
    python -m experiments.recursive_training report --out out/recursive \
        --write docs/navigation/recursive.md

`run` makes one training set of the navigation grid's vehicle and maneuvers (the `quick` preset,
random missions drawing straight runs, figure-eights and zigzags; 48 trajectories x 425 s, seed 77,
no grid seed) and trains on it:

- "onestep": a CNN-LSTM the usual way (one-step MSE on measured windows, `python -m
  auvsim.training pretrain`, 10 pings);
- copies of it fine-tuned on the rollout loss (`python -m auvsim.training recursive`, the model fed
  its own output): "recursive" on the bridged velocity's error over 60 s, "recursive_pos" on its
  integral, the displacement it adds to the position (`--target position`), "recursive_120" on the
  velocity's over 120 s, the grid's longest outage.

It scores all on the same validation starts (OUT/validation_rollout.json) and on 120 s rollouts of
each grid maneuver flown alone (OUT/maneuver_rollout.json: where a bridge drifts), and runs the
navigation grid's DVL outages (30 and 120 s, INS alone and the bridge; no normal operation) once
per seed with the four models, five times: with the bridge's fallback to the held velocity and
the σ tables calibrated as before this study (on random missions drawing all maneuvers, binned by
the last window's amplitude: `calibration_per_maneuver = false`, `rollout_regime_pings = 0`),
without the fallback (`bridge_fallback = false`: each estimator's own bridge, what the rollout loss
changes), and with the fallback and the σ tables binned by the velocity spread of the last 30
pings instead of the last window's amplitude (`rollout_regime_pings = 30`: a course held for half
a minute tells itself from a maneuver, where 1 Hz finite differences are mostly noise); then with
the rollouts calibrated on each maneuver flown alone, as the scenarios are
(`calibration_per_maneuver = true`; random missions hold no long straight run), with either
binning (both keys on: the navigation grid's default since). `report` gives per IMU grade and
outage (and per maneuver at the longest) the mean end error of INS alone and each bridge as a ratio
to it, the cells where a bridge is worse than INS alone beyond 2 standard errors of the paired
differences, and each estimator's rollout σ at 30 and 120 s on the grid's calibration set.
"""

from __future__ import annotations

import collections
import json
import sys
from pathlib import Path

import numpy as np

from experiments.navigation_grids import BEYOND_SE, mean_se, results, run_grids
from experiments.navigation_grids import main as main_cli

#: the training set: the grid's vehicle and maneuvers, another seed than any grid's
DATA = [
    "--preset", "quick", "--trajectories", "48", "--duration", "425", "--seed", "77",
    "--set", 'mission.maneuvers=["straight","figure_eight","zigzag"]',
]  # fmt: skip
#: the grid's outages only, bridged: no normal operation
OVERRIDES = ["outages_s=[30.0, 120.0]", "duration_s=300.0", 'modes=["ins_only", "bridge"]', "normal_operation=false"]
#: pings of measured velocity whose spread keys the σ bins in the "regime" condition (30 s at 1 Hz)
REGIME_PINGS = 30
#: the calibration before this study (the navigation grid's default now: each maneuver alone, spread bins)
MIXED_AMPLITUDE = ["calibration_per_maneuver=false", "rollout_regime_pings=0"]
#: condition folder -> (grid overrides, what it is)
CONDITIONS = {
    "fallback": (
        [*MIXED_AMPLITUDE],
        "with the fallback to the held velocity, the rollouts calibrated on random missions and binned by the last "
        "window's amplitude",
    ),
    "own": ([*MIXED_AMPLITUDE, "bridge_fallback=false"], "each estimator's own bridge (no fallback)"),
    "regime": (
        ["calibration_per_maneuver=false", f"rollout_regime_pings={REGIME_PINGS}"],
        f"with the fallback, the σ tables binned by the velocity spread of the last {REGIME_PINGS} pings",
    ),
    "per_maneuver": (
        ["calibration_per_maneuver=true", "rollout_regime_pings=0"],
        "with the fallback, the rollouts calibrated on each maneuver flown alone",
    ),
    "per_maneuver_regime": (
        ["calibration_per_maneuver=true", f"rollout_regime_pings={REGIME_PINGS}"],
        f"with the fallback, the rollouts calibrated on each maneuver flown alone and binned by the velocity "
        f"spread of the last {REGIME_PINGS} pings (the navigation grid's default)",
    ),
}
ESTIMATORS = ("truth", "zero", "ls4", "onestep", "recursive", "recursive_pos", "recursive_120")


def train(out: Path) -> dict[str, Path]:
    """The training set and the four checkpoints (each made only where it is missing)."""
    from auvsim.cli import main as auvsim
    from auvsim.training.cli import main as training

    data = out / "train.h5"
    if not data.exists() and auvsim(["generate", "--out", str(data), "-q", *DATA]) != 0:
        raise SystemExit("generating the training set failed")
    init = str(out / "onestep" / "model.pt")
    steps = {
        "onestep": ["pretrain", "--data", str(data), "--window", "10", "--seed", "0"],
        "recursive": ["recursive", "--init", init, "--data", str(data)],
        "recursive_pos": ["recursive", "--init", init, "--data", str(data), "--target", "position"],
        "recursive_120": ["recursive", "--init", init, "--data", str(data), "--horizon", "120"],
    }
    for name, args in steps.items():
        if not (out / name / "model.pt").exists() and training([*args, "--out", str(out / name), "-q"]) != 0:
            raise SystemExit(f"training {name} failed")
    return {name: out / name / "model.pt" for name in steps}


def _scores(runs, models: dict, horizon_s: float, every_s: float) -> dict:
    """{name: {starts, velocity_mse_m2ps2, position_mse_m2, sigma_end_mps, tau_end_s, drift_mmps2}} of
    zero, least squares over 4 pings and the models on the same rollout starts of `runs` (10 measured
    pings before each, `horizon_s` on its own output): the two rollout losses recursive training may
    lower, from navigation.rollout's NumPy recursion and scipy's cumulative trapezoid, the velocity's
    RMS error at the last ping, and its mean drift per axis (error at the last ping over τ, mm/s²)."""
    from scipy.integrate import cumulative_trapezoid

    from auvsim.estimation.cnn_lstm import CNNLSTMEstimator
    from auvsim.estimation.least_squares import LeastSquares, ZeroPredictor
    from auvsim.navigation.rollout import rollout_errors
    from auvsim.training.recursive import finite_starts

    X, T, V, TT = finite_starts(runs, 10, horizon_s, every_s)
    ests = {"zero": ZeroPredictor(), "ls4": LeastSquares(4)}
    ests.update({n: CNNLSTMEstimator.load(p) for n, p in models.items()})
    res = {}
    for name, est in ests.items():
        err = rollout_errors(est.predict, X, T, V, TT)[:, 1:]
        disp = cumulative_trapezoid(err, TT[:, 1:, None], axis=1, initial=0.0)
        tau = TT[:, -1] - TT[:, 1]
        res[name] = {
            "starts": len(X),
            "velocity_mse_m2ps2": float(np.mean(err**2)),
            "position_mse_m2": float(np.mean(disp**2)),
            "sigma_end_mps": float(np.sqrt(np.mean(err[:, -1] ** 2))),
            "tau_end_s": float(np.median(TT[:, -1] - TT[:, 0])),
            "drift_mmps2": (1e3 * (err[:, -1] / tau[:, None]).mean(0)).tolist(),
        }
    return res


def validation_rollout(out: Path, models: dict) -> dict:
    """_scores on the training set's validation trajectories, a start every 5 s, 60 s (the recursive
    models' own validation loss, for every estimator); written to OUT/validation_rollout.json."""
    from auvsim.data.reader import open_dataset
    from auvsim.training.recursive import trajectory_runs

    with open_dataset(out / "train.h5") as ds:
        res = _scores(trajectory_runs(ds, ds.trajectories("val")), models, 60.0, 5.0)
    (out / "validation_rollout.json").write_text(json.dumps(res, indent=2))
    return res


#: the grid's maneuvers, each flown alone as the grid's scenarios are (4 vehicles x 300 s, seed 123)
MANEUVER_DATA = ["--preset", "quick", "--trajectories", "4", "--duration", "300", "--seed", "123"]


def maneuver_rollout(out: Path, models: dict) -> dict:
    """{maneuver: _scores over 120 s, a start every 10 s} on a set flying that maneuver alone, as the
    grid's scenarios do (MANEUVER_DATA, the grid's preset): where a bridge drifts; written to
    OUT/maneuver_rollout.json."""
    from auvsim.cli import main as auvsim
    from auvsim.data.reader import open_dataset
    from auvsim.training.recursive import trajectory_runs

    res = {}
    for m in ("straight", "figure_eight", "zigzag"):
        path = out / f"rollout_{m}.h5"
        opts = ["--set", f'mission.maneuvers=["{m}"]']
        if not path.exists() and auvsim(["generate", "--out", str(path), "-q", *MANEUVER_DATA, *opts]) != 0:
            raise SystemExit(f"generating the {m} set failed")
        with open_dataset(path) as ds:
            res[m] = _scores(trajectory_runs(ds, ds.trajectories()), models, 120.0, 10.0)
    (out / "maneuver_rollout.json").write_text(json.dumps(res, indent=2))
    return res


def run(out: Path, seeds, conditions=tuple(CONDITIONS)) -> None:
    models = train(out)
    validation_rollout(out, models)
    maneuver_rollout(out, models)
    run_grids(out, seeds, CONDITIONS, conditions, OVERRIDES, models.values())


def _runs(out: Path, condition: str) -> tuple[dict, dict, list]:
    """({(seed, scenario, grade, outage, estimator): end error [m]} ('none': INS alone), {estimator:
    [rollout σ table of each seed]}, the seeds) of one condition."""
    found = results(out, condition)
    runs, sigma = {}, collections.defaultdict(list)
    for seed, data in found:
        for r in data["rows"]:
            if r["outage_s"] > 0 and r["nav_mode"] in ("ins_only", "bridge"):
                key = (seed, r["scenario"], r["imu_grade"], r["outage_s"], r["estimator"])
                runs[key] = r["pos_error_end_m"]
        for name, tab in data.get("rollout_sigma_mps", {}).items():
            sigma[name].append(tab)
    return runs, sigma, [seed for seed, _ in found]


def _cells(runs: dict, outage_only: float | None = None) -> dict:
    """{(grade, outage): {estimator: [(its end error, INS alone's) of each paired run]}}; with
    outage_only that outage's runs alone, keyed (grade, maneuver)."""
    cells = collections.defaultdict(lambda: collections.defaultdict(list))
    for (seed, scen, grade, outage, est), v in runs.items():
        base = runs.get((seed, scen, grade, outage, "none"))
        if est == "none" or base is None or outage_only not in (None, outage):
            continue
        cells[(grade, outage if outage_only is None else scen.split("/")[0])][est].append((v, base))
    return cells


def _names(runs: dict) -> list[str]:
    seen = dict.fromkeys(k[4] for k in runs if k[4] != "none")
    return [n for n in ESTIMATORS if n in seen] + [n for n in seen if n not in ESTIMATORS]


def table(runs: dict, outage_only: float | None = None) -> list[str]:
    """Markdown rows: per grade and outage (with outage_only: per grade and maneuver at that outage),
    INS alone's mean end error and each bridge's mean and ratio to it, a * where it is worse than
    INS alone beyond noise."""
    names, cells = _names(runs), _cells(runs, outage_only)
    rows = [
        f"| IMU grade | {'outage [s]' if outage_only is None else 'maneuver'} | runs | INS alone [m] | "
        + " | ".join(names)
        + " |",
        "| --- | --- | --- | --- | " + " | ".join("---" for _ in names) + " |",
    ]
    for (grade, col), c in sorted(cells.items()):
        first = next(iter(c.values()))
        base = np.mean([b for _, b in first])
        parts = []
        for n in names:
            pairs = np.asarray(c.get(n, []), float).reshape(-1, 2)
            if not len(pairs):
                parts.append("")
                continue
            m, se = mean_se(pairs[:, 0] - pairs[:, 1])
            star = " *" if m > BEYOND_SE * se else ""
            parts.append(f"{pairs[:, 0].mean():.2f} ({pairs[:, 0].mean() / base:.2f} x){star}")
        col = f"{col:g}" if outage_only is None else col
        rows.append(f"| {grade} | {col} | {len(first)} | {base:.2f} | " + " | ".join(parts) + " |")
    return rows


def nees_row(out: Path, condition: str) -> str | None:
    """A markdown row: of the (grade, outage, estimator) cells of one condition, pooled over its seeds,
    how many have a mean position-velocity NEES at the outage end (6 degrees of freedom) above and
    below its two-sided 95 % bounds (χ²(6n)/n at 2.5 and 97.5 %), the largest mean, and the cells above."""
    from auvsim.stress.navigation_report import nees_bounds

    cells = collections.defaultdict(list)
    for _, data in results(out, condition):
        for r in data["rows"]:
            if r["outage_s"] > 0 and r.get("nees_end") is not None:
                cells[(r["imu_grade"], r["outage_s"], r["estimator"])].append(r["nees_end"])
    if not cells:
        return None
    above, below, worst = [], 0, 0.0
    for (grade, outage, est), v in sorted(cells.items()):
        n, m = len(v), float(np.mean(v))
        lo, hi = nees_bounds(n)
        worst = max(worst, m)
        if m > hi:
            above.append(f"{grade} {outage:g} s {est} {m:.1f} (> {hi:.1f})")
        below += m < lo
    return f"| {condition} | {len(cells)} | {len(above)} | {below} | {worst:.2f} | {'; '.join(above) or '-'} |"


def sigma_rows(sigma: dict) -> list[str]:
    """Markdown rows: each estimator's rollout σ [m/s] at 30 and 120 s, mean over seeds."""
    rows = []
    for n in [x for x in ESTIMATORS if x in sigma] + [x for x in sigma if x not in ESTIMATORS]:
        s30, s120 = (np.mean([t[k] for t in sigma[n]]) for k in ("30", "120"))
        rows.append(f"| {n} | {len(sigma[n])} | {s30:.3f} | {s120:.3f} |")
    return rows


def report(out: Path, write=None) -> str:
    text = [
        "# Training for recursive use: the rollout loss against the bridge's compounding\n",
        "Made by `python -m experiments.recursive_training run --out OUT --seeds 0 1 2` and `python -m "
        "experiments.recursive_training report --out OUT --write docs/navigation/recursive.md` (the module's "
        "docstring says what each step is). `onestep`: a CNN-LSTM (10 pings) trained on measured windows; "
        "`recursive`: the same model fine-tuned on the rollout loss of the bridged velocity (60 s of its own "
        "output, auvsim/training/recursive.py), `recursive_pos` on that of its integral, the displacement, "
        "`recursive_120` on the velocity's over 120 s. All "
        "are trained on one synthetic set of the grid's vehicle and "
        "maneuvers, no sea data. Cells: the mean horizontal error at the end of the outage [m] over the "
        "paired runs (same seed, scenario and IMU grade) and its ratio to INS alone's; * where the bridge is "
        f"worse than INS alone by more than {BEYOND_SE:g} standard errors of the paired differences.\n",
    ]
    fits = [(n, out / n / "history.json") for n in ("recursive", "recursive_pos", "recursive_120")]
    if any(h.exists() for _, h in fits):
        text += ["## Recursive fine-tuning\n"]
    for name, path in fits:
        if not path.exists():
            continue
        h = json.loads(path.read_text())
        unit = "m²" if h["config"].get("target") == "position" else "m²/s²"
        what = "displacement" if unit == "m²" else "velocity"
        kept = "the model it started from" if h["best_epoch"] == 0 else f"epoch {h['best_epoch']}"
        text.append(
            f"- `{name}`: the bridged {what}'s rollout MSE over {h['config']['horizon_s']:g} s on the validation trajectories "
            f"{h['val_loss_initial']:.4f} {unit} before, {min([h['val_loss_initial'], *h['val_loss']]):.4f} after "
            f"(kept: {kept}; {len(h['val_loss'])} epochs, {h['starts_train']} training and {h['starts_val']} "
            f"validation starts, {sum(h['epoch_s']):.0f} s; loss curve `OUT/{name}/loss.png`)."
        )
    text.append("")
    val = out / "validation_rollout.json"
    if val.exists():
        text += [
            "Both rollout losses (navigation.rollout's NumPy recursion, scipy's trapezoid) of every estimator on "
            "the same starts (those trajectories, a start every 5 s after 10 measured pings, 60 s on its own "
            "output): the mean squared error of the bridged velocity, of its integral (the displacement it adds "
            "to the position), and the velocity's RMS error at the last ping:\n",
            "| estimator | starts | velocity MSE [m²/s²] | displacement MSE [m²] | σ at the last ping [m/s] | "
            "its τ [s] |",
            "| --- | --- | --- | --- | --- | --- |",
            *(
                f"| {n} | {v['starts']} | {v['velocity_mse_m2ps2']:.4f} | {v['position_mse_m2']:.2f} | "
                f"{v['sigma_end_mps']:.3f} | {v['tau_end_s']:.0f} |"
                for n, v in json.loads(val.read_text()).items()
            ),
            "",
        ]
    man = out / "maneuver_rollout.json"
    if man.exists():
        text += [
            "## Rollouts per maneuver, 120 s\n",
            "Each maneuver flown alone, as the grid's scenarios are (`auvsim generate "
            + " ".join(MANEUVER_DATA)
            + " --set 'mission.maneuvers=[M]'`), a start every 10 s: the bridged velocity's RMS error at 120 s, "
            "the displacement's RMS over the horizon, and the mean drift of the velocity error (its value at "
            "120 s over 120 s) per axis, surge / sway / heave [mm/s²]:\n",
            "| maneuver | estimator | starts | σ at 120 s [m/s] | displacement RMS [m] | drift [mm/s²] |",
            "| --- | --- | --- | --- | --- | --- |",
            *(
                f"| {m} | {n} | {v['starts']} | {v['sigma_end_mps']:.3f} | {np.sqrt(v['position_mse_m2']):.2f} | "
                + " / ".join(f"{d:+.2f}" for d in v["drift_mmps2"])
                + " |"
                for m, per in json.loads(man.read_text()).items()
                for n, v in per.items()
            ),
            "",
        ]
    for c, (_, title) in CONDITIONS.items():
        runs, sigma, seeds = _runs(out, c)
        if not runs:
            continue
        longest = max(k[3] for k in runs)
        text += [f"## End error, {title} ({len(seeds)} seeds)\n", *table(runs), ""]
        text += [f"Per maneuver at {longest:g} s:\n", *table(runs, longest), ""]
        if c == "own" and sigma:
            text += [
                "## Rollout σ on the grid's calibration set (mean over seeds)\n",
                "| estimator | seeds | σ at 30 s [m/s] | σ at 120 s [m/s] |",
                "| --- | --- | --- | --- |",
                *sigma_rows(sigma),
                "",
            ]
    nees = [r for r in (nees_row(out, c) for c in CONDITIONS) if r]
    if nees:
        text += [
            "## Consistency\n",
            "Position-velocity NEES at the end of each outage, mean per (IMU grade, outage, estimator) cell over "
            "its runs and seeds, against the two-sided 95 % bounds of that mean:\n",
            "| condition | cells | above | below | largest mean | above: which |",
            "| --- | --- | --- | --- | --- | --- |",
            *nees,
            "",
        ]
    return "\n".join(text)


def main(argv=None) -> int:
    return main_cli(argv, __doc__, CONDITIONS, run, report, estimators=False)


if __name__ == "__main__":
    sys.exit(main())
