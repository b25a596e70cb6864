"""Does the hybrid fall back to its core out of regime? Its whole correction, the per-axis gate, and the
correction scaled per axis on validation windows, on the regime folds' own checkpoints (no retraining).

    python -m experiments.gate_check --runs out/regimes --seeds 0 1 [--sea ../shared/data/snapir_akit] --write docs/gate_check.md

For each fold of `python -m experiments.regime_folds run` (its OUT/sS/REGIME/{as_recorded,aligned}/
{hybrid,hybrid_pretrained}/model.pt) the same network three ways: with the whole correction
(scale 1; one amplitude edge over the three axes, `gate_axes` "all"), with the per-axis gate
(auvsim/estimation/hybrid.py, `gate_axes` "each", bound and edges calibrated on the very windows
the checkpoint was calibrated on: the fold's augmented sea training windows for the fine-tuned
hybrid, its synthetic training windows for the sim-only one), and with the correction's share per
axis α fitted on the fold's validation windows (HybridEstimator.fit_scale, what training does
since it exists: the last 20 % of each training trajectory, or the synthetic val split), and with
the least of the shares fitted on each validation trajectory alone (fit_scale(groups=tid)), scored
beside their core (least squares or a linear filter) on the fold's test regime, and on its test
windows with one axis's velocity variations scaled by 2 and 4 (the label scaled with them; the
DVL noise too). Sea data is imported into a temporary folder and removed after; nothing outside
Snapir 1-10 is read.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np

from auvsim import console
from auvsim.data.reader import open_dataset
from auvsim.estimation.hybrid import HybridEstimator
from auvsim.estimation.interface import load_estimator
from auvsim.estimation.least_squares import LeastSquares
from auvsim.importers.align import align_dataset
from auvsim.importers.snapir import import_snapir
from auvsim.training.data import Augmentation, train_val
from auvsim.training.evaluate import evaluate

from .regime_folds import DEFAULT_SEA, REGIMES, SEA, _spec

LOG = console.logger("gate_check")
PROTOCOL_DIRS = {"as recorded": "as_recorded", "aligned": "aligned"}
#: checkpoint folder -> (row name, calibrated on sea training windows?)
HYBRIDS = {"hybrid": ("hybrid, fine-tuned", True), "hybrid_pretrained": ("hybrid, sim only", False)}
SCALES = (2.0, 4.0)


def per_axis(h: HybridEstimator, tr) -> HybridEstimator:
    """The same network and core with the per-axis gate, calibrated on `tr`."""
    out = HybridEstimator.calibrate(h.core, h.correction, tr.X, tr.t, tr.valid, tr.y, gate_axes="each")
    out.name = h.name
    return out


def core_label(core) -> str:
    return f"least squares N={core.window}" if isinstance(core, LeastSquares) else f"linear filter, {core.lags} lags"


def scaled(test, axis: int, s: float):
    """Test windows with axis `axis`'s velocity variations about each window's mean scaled by s, and
    the label with them."""
    X = test.X.copy()
    m = X[:, :, axis].mean(1, keepdims=True)
    X[:, :, axis] = m + s * (X[:, :, axis] - m)
    y = test.y.copy()
    y[:, axis] *= s
    return X, y


def axis_rmse(est, X, t, valid, y, axis: int, ok_all) -> float:
    a, ok = est.predict(X, t, valid)
    keep = ok_all & ok
    return float(np.sqrt(np.mean((a[keep, axis] - y[keep, axis]) ** 2)))


def check_fold(fold: Path, sea: Path, syn: Path, seed: int, protocol: str) -> dict:
    """Scores of one fold and protocol: {row: {"rmse", "rmse_xyz"}}, and the scaled-axis test."""
    pdir = fold / PROTOCOL_DIRS[protocol]
    rows, scaled_rows = {}, {}
    with open_dataset(sea) as ds:
        for folder, (row, on_sea) in HYBRIDS.items():
            h = load_estimator(str(pdir / folder / "model.pt"))
            h.scale = np.ones(3)  # the whole correction (checkpoints from before fit_scale hold no other)
            window = h.correction.window
            if on_sea:
                tr, va = train_val(ds, window, "vdot_b", augmentation=Augmentation(copies=1), seed=seed)
            else:
                with open_dataset(syn) as s:
                    tr, va = train_val(s, window, "vdot_b", seed=seed, label_source="central_difference")
            each = per_axis(h, tr)
            scaled_h = HybridEstimator.from_checkpoint(h.correction)
            alpha = scaled_h.fit_scale(va.X, va.t, va.valid, va.y)
            least_h = HybridEstimator.from_checkpoint(h.correction)
            alpha_least = least_h.fit_scale(va.X, va.t, va.valid, va.y, groups=va.tid)
            core = h.core
            core.name = f"{row}: its core ({core_label(core)})"
            res = evaluate(
                ds,
                [h, each, scaled_h, least_h, core],
                "test",
                "vdot_b",
                names=[
                    f"{row}: whole correction",
                    f"{row}: gate per axis",
                    f"{row}: scaled on validation",
                    f"{row}: least share over validation trajectories",
                    core.name,
                ],
            )
            rows.update({k: {"rmse": v["rmse"], "rmse_xyz": v["rmse_xyz"]} for k, v in res["results"].items()})
            rows[f"{row}: scaled on validation"]["scale"] = alpha.tolist()
            rows[f"{row}: least share over validation trajectories"]["scale"] = alpha_least.tolist()
            test = res["_test"]
            ok_all = np.ones(len(test), bool)
            for axis in range(3):
                for s in SCALES:
                    X, y = scaled(test, axis, s)
                    for name, est in (
                        ("whole correction", h),
                        ("gate per axis", each),
                        ("scaled on validation", scaled_h),
                        ("least share", least_h),
                        ("core", core),
                    ):
                        key = f"{row} | {'xyz'[axis]} x {s:g} | {name}"
                        scaled_rows[key] = axis_rmse(est, X, test.t, test.valid, y, axis, ok_all)
    return {"rows": rows, "scaled": scaled_rows}


def run(args) -> dict:
    runs = Path(args.runs)
    cal = json.loads((runs / "sea_calibration" / "calibration.json").read_text())
    regs = json.loads((runs / "regimes.json").read_text())["regimes"]
    results = []
    with tempfile.TemporaryDirectory(prefix="auvsim-gate-") as tmp:
        for name in REGIMES:
            test = regs[name]
            train = [k for k in SEA if k not in test]
            raw, aligned = Path(tmp) / "fold.h5", Path(tmp) / "fold_aligned.h5"
            import_snapir(args.sea, raw, train=_spec(train), test=_spec(test), overwrite=True)
            align_dataset(raw, aligned, cal, overwrite=True)
            for seed in args.seeds:
                fold = runs / f"s{seed}" / name.replace(" ", "_")
                if not (fold / "result.json").exists():
                    LOG.warning(f"no fold {fold}: skipped")
                    continue
                for protocol, sea, syn in (
                    ("as recorded", raw, fold / "synthetic.h5"),
                    ("aligned", aligned, fold / "synthetic_aligned.h5"),
                ):
                    LOG.info(f"seed {seed}, {name}, {protocol}")
                    r = check_fold(fold, sea, syn, seed, protocol)
                    results.append({"regime": name, "seed": seed, "protocol": protocol, **r})
    return {"results": results, "seeds": args.seeds, "runs": str(runs)}


def report(data: dict, command: str) -> str:
    res = data["results"]
    lines = [
        "# The hybrid out of regime: its whole correction, the per-axis gate, the correction scaled on validation "
        "(vdot_b RMSE, m/s², mean over seeds)",
        "",
        f"Made by `{command}` from the regime folds' checkpoints (docs/regime_folds.md; seeds "
        f"{' '.join(map(str, data['seeds']))}). Each hybrid is scored with its whole correction (one "
        "amplitude edge over the three axes), with the per-axis gate calibrated on the same training windows, and "
        "with the correction's share per axis α fitted on the fold's validation windows (what training now does: "
        "HybridEstimator.fit_scale), and with the least of the shares fitted on each validation trajectory alone "
        "(fit_scale with groups: the share that every training trajectory's held-out end supports), beside its own "
        "core (least squares or a linear filter), on the same test "
        "windows. A learned estimator that degrades gracefully is no worse than its core where its inputs leave "
        "the training range.",
        "",
    ]
    for protocol in ("as recorded", "aligned"):
        lines += [
            f"## {protocol}",
            "",
            "| regime | estimator | whole correction | gate per axis | scaled on validation (α x / y / z) "
            "| least share over validation trajectories (α x / y / z) | its core |",
        ]
        lines.append("| --- | --- | --- | --- | --- | --- | --- |")
        for name in REGIMES:
            rs = [r for r in res if r["regime"] == name and r["protocol"] == protocol]
            if not rs:
                continue
            for row in ("hybrid, fine-tuned", "hybrid, sim only"):

                def mean(suffix):
                    v = [x["rmse"] for r in rs for k, x in r["rows"].items() if k.startswith(f"{row}: {suffix}")]
                    return np.mean(v)

                allx, each, core = mean("whole correction"), mean("gate per axis"), mean("its core")

                def scaled_cell(suffix):
                    v = [x for r in rs for k, x in r["rows"].items() if k == f"{row}: {suffix}"]
                    if not v:  # results from before this variant
                        return "–", np.inf
                    m, alpha = np.mean([x["rmse"] for x in v]), np.mean([x["scale"] for x in v], 0)
                    return f"{m:.4f} ({m / core:.2f}; {' / '.join(f'{a:.2f}' for a in alpha)})", m

                sc, sc_m = scaled_cell("scaled on validation")
                least, least_m = scaled_cell("least share over validation trajectories")
                best = min(allx, each, sc_m, least_m)
                lines.append(
                    f"| {name} | {row} | {allx:.4f} ({allx / core:.2f}) | {each:.4f} ({each / core:.2f}) | "
                    f"{sc} | {least} | {core:.4f} |" + (" core ahead of all |" if core < best else "")
                )
        lines += ["", "In brackets: over the core's RMSE.", ""]
    lines += [
        "## One axis scaled (all folds, both protocols, mean RMSE on that axis over the core's)",
        "",
        "| estimator | axis x scale | whole correction | gate per axis | scaled on validation | least share |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    keys = sorted({k.rsplit(" | ", 1)[0] for r in res for k in r["scaled"]})
    for key in keys:
        ratio = {}
        for name in ("whole correction", "gate per axis", "scaled on validation", "least share"):
            v = [
                r["scaled"][f"{key} | {name}"] / r["scaled"][f"{key} | core"]
                for r in res
                if f"{key} | {name}" in r["scaled"]
            ]
            ratio[name] = f"{np.mean(v):.3f}" if v else "–"
        est, axis = key.split(" | ")
        lines.append(
            f"| {est} | {axis} | {ratio['whole correction']} | {ratio['gate per axis']} | "
            f"{ratio['scaled on validation']} | {ratio['least share']} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = console.parser(prog="python -m experiments.gate_check", description=__doc__.splitlines()[0])
    ap.add_argument(
        "--runs", required=True, help="the regime folds' output folder (experiments.regime_folds run --out)"
    )
    ap.add_argument("--sea", default=str(DEFAULT_SEA), help="Snapir A-KIT folder")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="the folds' seeds to check")
    ap.add_argument("--write", help="markdown file to write (e.g. docs/gate_check.md)")
    args = ap.parse_args(argv)
    if not (Path(args.runs) / "regimes.json").is_file():
        return console.error(
            "python -m experiments.gate_check", f"{args.runs}: no regimes.json (run experiments.regime_folds first)"
        )
    data = run(args)
    command = "python -m experiments.gate_check --runs " + args.runs + " --seeds " + " ".join(map(str, args.seeds))
    text = report(data, command + (f" --write {args.write}" if args.write else ""))
    (Path(args.runs) / "gate_check.json").write_text(json.dumps(data, indent=1))
    if args.write:
        Path(args.write).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
