"""Cross-validated sim-to-real experiments over the Snapir sea trajectories, with the hybrid.

    python -m experiments.crossval run --synthetic data/snapir_calibrated.h5 --sea data/snapir.h5 \\
        --out runs/cv --label vdot_b --seeds 0 1 2 [--efficiency] [--pretrained runs/exp_snapir_calibrated]
    python -m experiments.crossval report --out runs/cv --write docs/crossval.md
    python -m experiments.crossval amplitude --synthetic data/snapir_calibrated.h5 --out runs/cv --label vdot_b

Folds by trajectory: the sea trajectories are cut into consecutive pairs (1–2, 3–4, …, 9–10);
each fold tests on one pair and trains on the other eight (the last 20 % of each for
validation). Per label and seed, once: the CNN-LSTM pre-trained on the synthetic train split
(or taken from --pretrained, the `experiments.paper_split` run of the same data and seed) and the
hybrid's correction pre-trained on the synthetic residuals. Per fold: least squares with its
window chosen on the fold's training trajectories, the zero predictor, the sim-only CNN-LSTM
and hybrid (no sea data), and for n training trajectories (all eight, or with --efficiency the
first 1, 3 and 8 of them): CNN-LSTM sea-only and fine-tuned (learning rate by validation loss),
hybrid sea-only and fine-tuned — all scored on the same test windows of the fold.

`amplitude` scales the synthetic test windows' velocity variations about each window's mean by
k = 1, 2, 4, 8 (accelerations, labels and noise scale by k) and reports each estimator's RMSE
relative to the label RMS: how it behaves outside its training range.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from auvsim import console, jsonio
from auvsim.data.reader import DatasetError, open_dataset
from auvsim.data.windows import Windows, load_windows
from auvsim.estimation.cnn_lstm import CNNLSTMConfig, CNNLSTMEstimator
from auvsim.estimation.interface import load_estimator
from auvsim.estimation.least_squares import LeastSquares, ZeroPredictor, select_ls_window
from auvsim.training.data import Augmentation, train_val
from auvsim.training.evaluate import evaluate
from auvsim.training.hybrid import fit_hybrid
from auvsim.training.loop import TrainConfig, fit

from .paper_split import finetune_by_validation, load_results

SEA_IDS = [f"snapir{k:02d}" for k in range(1, 11)]
FOLDS = [SEA_IDS[i : i + 2] for i in range(0, 10, 2)]
HEADLINE = ["snapir08", "snapir09", "snapir10"]


def pretrain(syn, args, seed, out: Path):
    """(CNN-LSTM checkpoint path, hybrid-correction checkpoint path, synthetic LS window)."""
    tag = f"{args.label}_s{seed}"
    tr, va = train_val(syn, args.window, args.label, seed=seed, label_source="central_difference")
    ls_syn = select_ls_window(tr.X, tr.t, tr.valid, tr.y).window
    cnn = (
        Path(args.pretrained) / f"pretrain_{tag}" / "model.pt"
        if args.pretrained
        else out / f"pretrain_{tag}" / "model.pt"
    )
    if not cnn.exists():
        est = CNNLSTMEstimator(CNNLSTMConfig(window=args.window), name="pretrained", seed=seed)
        fit(
            est,
            tr,
            va,
            TrainConfig(seed=seed, epochs=args.epochs),
            cnn.parent,
            progress=False,
            extra={"label": args.label},
        )
    corr = out / f"hybrid_pretrain_{tag}" / "model.pt"
    if not corr.exists():
        hyb = fit_hybrid(tr, va, ls_syn, seed, args.epochs, window=args.window)
        corr.parent.mkdir(parents=True, exist_ok=True)
        hyb.save(corr, label=args.label)
    return cnn, corr, ls_syn


def run(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    syn, sea = open_dataset(args.synthetic), open_dataset(args.sea)
    missing = [t for t in SEA_IDS if t not in sea.trajectories()]
    if missing:
        raise DatasetError(f"{args.sea}: needs trajectories {SEA_IDS}, missing {missing}")
    path = out / f"results_{args.label}.json"
    results = json.loads(path.read_text()) if path.exists() else []
    done = {(r["seed"], r["fold"], r["n_train"]) for r in results}
    folds = FOLDS
    if args.folds:
        want = [f"snapir{int(a):02d}-snapir{int(b):02d}" for a, b in (x.split("-") for x in args.folds.split(","))]
        folds = [f for f in FOLDS if "-".join(f) in want]
        if len(folds) != len(want):
            raise ValueError(f"--folds {args.folds}: folds are 1-2, 3-4, 5-6, 7-8, 9-10")
    for seed in args.seeds:
        cnn_path, corr_path, _ = pretrain(syn, args, seed, out)
        pre = CNNLSTMEstimator.load(cnn_path)
        pre.name = "sim-only CNN-LSTM"
        pre_h = load_estimator(str(corr_path))
        pre_h.name = "sim-only hybrid"
        for fold in folds:
            train_ids = [t for t in SEA_IDS if t not in fold]
            sizes = (1, 3, len(train_ids)) if args.efficiency else (len(train_ids),)
            for n in sizes:
                if (seed, "-".join(fold), n) in done:
                    continue
                tids = train_ids[:n]
                tr, va = train_val(sea, args.window, args.label, tids, augmentation=Augmentation(copies=1), seed=seed)
                ls_w = select_ls_window(tr.X, tr.t, tr.valid, tr.y).window
                models = {"sim-only CNN-LSTM": pre, "sim-only hybrid": pre_h}
                if not args.skip_sea_only:  # these do not depend on the synthetic data
                    scratch = CNNLSTMEstimator(CNNLSTMConfig(window=args.window), name="sea-only CNN-LSTM", seed=seed)
                    fit(scratch, tr, va, TrainConfig(seed=seed, epochs=args.epochs), None, progress=False)
                    models["sea-only CNN-LSTM"] = scratch
                    models["sea-only hybrid"] = fit_hybrid(tr, va, ls_w, seed, args.epochs, window=args.window)
                models["fine-tuned CNN-LSTM"] = finetune_by_validation(cnn_path, tr, va, seed, args.epochs)[0]
                models["fine-tuned hybrid"] = fit_hybrid(
                    tr, va, ls_w, seed, args.epochs, init=corr_path, window=args.window
                )
                res = evaluate(
                    sea,
                    list(models.values()),
                    "test",
                    args.label,
                    ls_train_trajectories=tids,
                    names=list(models),
                    test_trajectories=fold,
                )
                r = res["results"]
                row = {
                    "label": args.label,
                    "seed": seed,
                    "fold": "-".join(fold),
                    "n_train": n,
                    "train": tids,
                    "windows": res["windows"],
                    "ls_window": res["ls_window"],
                    "rmse": {
                        k if not k.startswith("least squares") else "least squares": v["rmse"] for k, v in r.items()
                    },
                    "rmse_xyz": {
                        k if not k.startswith("least squares") else "least squares": v["rmse_xyz"] for k, v in r.items()
                    },
                }
                results.append(row)
                path.write_text(jsonio.dumps(results, indent=1))
                print(
                    json.dumps(
                        {"seed": seed, "fold": row["fold"], "n": n, **{k: round(v, 4) for k, v in row["rmse"].items()}}
                    ),
                    flush=True,
                )
    print(f"wrote {path}")


def _scaled(s: Windows, k: float) -> Windows:
    mean = np.nanmean(np.where(s.valid[..., None], s.X, np.nan), axis=1, keepdims=True)
    return Windows(mean + k * (s.X - mean), s.t, s.valid, k * s.y, s.tid, s.ping)


def amplitude(args):
    """Synthetic test windows scaled by k; RMSE / label RMS for zero, LS, the sim-only CNN-LSTM and hybrid."""
    out = Path(args.out)
    syn = open_dataset(args.synthetic)
    rows = []
    for seed in args.seeds:
        cnn_path, corr_path, ls_syn = pretrain(syn, args, seed, out)
        ests = {
            "zero": ZeroPredictor(),
            f"least squares (N={ls_syn})": LeastSquares(ls_syn),
            "CNN-LSTM": CNNLSTMEstimator.load(cnn_path),
            "hybrid": load_estimator(str(corr_path)),
        }
        n_max = max(e.window for e in ests.values())
        test = load_windows(syn, "test", n_max, args.label, label_source="central_difference")

        def score(s, row):
            y_rms = float(np.sqrt(np.mean(np.sum(s.y**2, 1))))
            row["label_rms"], row["windows"], row["ls_window"] = y_rms, len(s), ls_syn
            for name, e in ests.items():
                a, ok = e.predict(s.X, s.t, s.valid)
                row[name.split(" (")[0]] = float(np.sqrt(np.mean(np.sum((a[ok] - s.y[ok]) ** 2, 1)))) / y_rms
            rows.append(row)
            print(json.dumps(row), flush=True)

        for k in (1, 2, 4, 8):
            score(_scaled(test, k), {"seed": seed, "source": "scaled", "k": k})
        if args.rough:
            # real large accelerations: windows of a rougher, held-out synthetic set, binned by the
            # label's magnitude relative to the RMS label of the pre-training set's train split
            tr, _ = train_val(syn, args.window, args.label, seed=seed, label_source="central_difference")
            ref = float(np.sqrt(np.mean(np.sum(tr.y**2, 1))))
            with open_dataset(args.rough) as rough:
                w = load_windows(rough, "test", n_max, args.label, label_source="central_difference")
            mag = np.linalg.norm(w.y, axis=1) / ref
            for k, hi in ((1, 2), (2, 4), (4, 8), (8, np.inf)):
                sel = (mag >= k) & (mag < hi)
                if sel.sum() >= 10:
                    score(w.subset(sel), {"seed": seed, "source": f"rough:{Path(args.rough).name}", "k": k})
    (out / f"amplitude_{args.label}.json").write_text(jsonio.dumps(rows, indent=1))


def ablation(folders, names, label="vdot_b") -> str:
    """Per synthetic set (one run folder each): mean and worst fold of the models that use it."""
    models = ["sim-only CNN-LSTM", "sim-only hybrid", "fine-tuned CNN-LSTM", "fine-tuned hybrid"]
    lines = [
        "| synthetic set | " + " | ".join(f"{m} mean / worst" for m in models) + " | seeds |",
        "| --- |" + " --- |" * (len(models) + 1),
    ]
    runs = []
    for folder in folders:
        rows = [r for r in load_results(folder, "experiments.crossval") if r["label"] == label]
        n = max(r["n_train"] for r in rows)
        runs.append([r for r in rows if r["n_train"] == n])
    # the same seeds and folds for every set: those all of them have finished
    common = set.intersection(*({(r["seed"], r["fold"]) for r in rows} for rows in runs))
    for rows, name in zip(runs, names):
        rows = [r for r in rows if (r["seed"], r["fold"]) in common]
        folds = list(dict.fromkeys(r["fold"] for r in rows))
        cells = []
        for m in models:
            per = [np.mean([r["rmse"][m] for r in rows if r["fold"] == f and m in r["rmse"]]) for f in folds]
            cells.append(f"{np.mean(per):.4f} / {max(per):.4f}")
        lines.append(
            f"| {name} | " + " | ".join(cells) + f" | {','.join(map(str, sorted({r['seed'] for r in rows})))} |"
        )
    return "\n".join(lines)


def report(args) -> str:
    folders = args.out
    out = Path(folders[0])
    rows = load_results(out, "experiments.crossval")
    names = list(dict.fromkeys(k for r in rows for k in r["rmse"]))
    lines = []
    for label in dict.fromkeys(r["label"] for r in rows):
        for n in sorted({r["n_train"] for r in rows if r["label"] == label}, reverse=True):
            sel = [r for r in rows if r["label"] == label and r["n_train"] == n]
            folds = list(dict.fromkeys(r["fold"] for r in sel))
            seeds = sorted({r["seed"] for r in sel})
            lines += [
                f"### {label}, {n} sea training trajectories per fold (seeds {','.join(map(str, seeds))})",
                "",
                "| estimator | " + " | ".join(f"test {f}" for f in folds) + " | mean | worst fold | "
                "x / y / z (mean) | folds better than least squares |",
                "| --- |" + " --- |" * (len(folds) + 4),
            ]
            for name in [m for m in names if all(m in r["rmse"] for r in sel)]:
                per_fold = [np.mean([r["rmse"][name] for r in sel if r["fold"] == f]) for f in folds]
                ls_fold = [np.mean([r["rmse"]["least squares"] for r in sel if r["fold"] == f]) for f in folds]
                xyz = np.mean([r["rmse_xyz"][name] for r in sel], axis=0)
                better = sum(p < q for p, q in zip(per_fold, ls_fold))
                lines.append(
                    f"| {name} | "
                    + " | ".join(f"{v:.4f}" for v in per_fold)
                    + f" | {np.mean(per_fold):.4f} | {max(per_fold):.4f} | "
                    + " / ".join(f"{v:.4f}" for v in xyz)
                    + f" | {'–' if name == 'least squares' else f'{better} of {len(folds)}'} |"
                )
            ls_win = sorted({r["ls_window"] for r in sel})
            lines += ["", f"Least-squares windows chosen on the training trajectories: N = {ls_win}.", ""]
    for p in sorted(out.glob("amplitude_*.json")):
        amp = json.loads(p.read_text())
        label = p.stem.split("_", 1)[1]
        ests = [k for k in amp[0] if k not in ("seed", "k", "label_rms", "ls_window", "source", "windows")]
        for source in dict.fromkeys(r.get("source", "scaled") for r in amp):
            part = [r for r in amp if r.get("source", "scaled") == source]
            what = (
                "the synthetic test windows with their velocity variations scaled by k (accelerations, "
                "labels and noise × k)"
                if source == "scaled"
                else f"test windows of `{source.split(':', 1)[1]}` whose label magnitude is k to 2k times the "
                "RMS label of the pre-training set"
            )
            lines += [
                f"### Amplitude test ({label}): RMSE / label RMS on {what} (mean over seeds "
                f"{sorted({r['seed'] for r in part})})",
                "",
                "| k | windows | label RMS (m/s²) | " + " | ".join(ests) + " |",
                "| --- | --- | --- |" + " --- |" * len(ests),
            ]
            for k in sorted({r["k"] for r in part}):
                sel = [r for r in part if r["k"] == k]
                lines.append(
                    f"| {k} | {sel[0].get('windows', '')} | {np.mean([r['label_rms'] for r in sel]):.4f} | "
                    + " | ".join(f"{np.mean([r[e] for r in sel]):.3f}" for e in ests)
                    + " |"
                )
            lines.append("")
    if len(folders) > 1:
        labels = args.names or [Path(f).name for f in folders]
        lines += [
            "### Ablation of the synthetic pre-training set (vdot_b, all sea training trajectories of "
            "each fold; same folds and seeds)",
            "",
            ablation(folders, labels),
            "",
        ]
    text = "\n".join(lines)
    if args.write:
        Path(args.write).write_text(
            "# Cross-validated sim-to-real results\n\n"
            f"Written by `python -m experiments.crossval report --out {' '.join(folders)}"
            f"{' --names ' + ' '.join(args.names) if args.names else ''} --write {args.write}` "
            "(see the module docstring of experiments/crossval.py for the protocol; the commands of each run "
            "are in the docs that cite this file). Vector RMSE in m/s², body FRD, on each fold's test "
            "trajectories; per-fold values are means over seeds.\n\n" + (args.preamble or "") + text + "\n"
        )
    print(text)
    return text


def main(argv=None) -> int:
    ap = console.parser(prog="python -m experiments.crossval", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("run", "amplitude"):
        p = sub.add_parser(name)
        p.add_argument("--synthetic", required=True)
        if name == "run":
            p.add_argument("--sea", required=True)
            p.add_argument("--efficiency", action="store_true", help="also n = 1 and 3 training trajectories")
            p.add_argument("--folds", help="only these folds, e.g. 9-10 or 1-2,5-6")
            p.add_argument(
                "--skip-sea-only",
                action="store_true",
                help="only the models that use the synthetic data (for ablations of the synthetic set)",
            )
        p.add_argument("--out", required=True)
        p.add_argument("--label", default="vdot_b", choices=("vdot_b", "a_inertial_b"))
        p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
        p.add_argument("--window", type=int, default=10)
        p.add_argument("--epochs", type=int, default=30)
        p.add_argument(
            "--pretrained", help="folder of a experiments.paper_split run with pretrain_<label>_s<seed>/model.pt"
        )
        if name == "amplitude":
            p.add_argument("--rough", help="a held-out rougher dataset whose windows are binned by label magnitude")
    p = sub.add_parser("report")
    p.add_argument("--out", required=True, nargs="+", help="run folder; more folders add an ablation table")
    p.add_argument("--names", nargs="+", help="names of the folders' synthetic sets in the ablation table")
    p.add_argument("--write")
    p.add_argument("--preamble", default="", help="text placed before the tables in --write")
    args = ap.parse_args(argv)
    try:
        {"run": run, "amplitude": amplitude, "report": report}[args.cmd](args)
    except (DatasetError, FileNotFoundError, ValueError) as exc:
        return console.error("crossval", exc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
