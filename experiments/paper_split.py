"""Reproduce the experiments of the README (synthetic, sea, data efficiency).

    python -m experiments.paper_split run --synthetic data/paper.h5 --sea data/snapir.h5 \
        --out runs/experiments --label vdot_b --seeds 0 1 2
    python -m experiments.paper_split report --out runs/experiments    # markdown tables

Datasets: `generate.py --preset paper` and `python -m auvsim.importers.snapir` (Snapir
trajectories 1–7 train, 8–10 test). Per label and seed:
  1. synthetic: pre-train on the synthetic train split (val split for early
     stopping), test on the synthetic test split; the synthetic labels are
     computed by central differences at the DVL rate, as the sea labels are
     (--label-source stored: the dynamics' instantaneous accelerations);
  2. sea: (a) CNN-LSTM trained on sea data only (1–7, paper augmentation:
     one noisy copy per trajectory; the last 20 % of each for validation),
     (b) the pre-trained model without fine-tuning, (c) pre-trained then
     fine-tuned on 1–7 with the label normalisation recomputed on the sea data
     and the learning rate (1e-4, 3e-4 or 1e-3) chosen by validation loss —
     all tested on 8–10;
  3. data efficiency (with --efficiency): fine-tuned vs from scratch when
     only the first 1, 3 or 7 sea trajectories are used for training.
Every table also has the zero predictor and least squares (window chosen on
the training trajectories) on identical windows.
"""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

import numpy as np

from auvsim import console, jsonio
from auvsim.data.labels import DEFAULT_LABEL_SOURCE, LABEL_SOURCES
from auvsim.data.reader import DatasetError, open_dataset
from auvsim.estimation.cnn_lstm import CNNLSTMConfig, CNNLSTMEstimator
from auvsim.importers.align import protocol
from auvsim.training.data import Augmentation, train_val
from auvsim.training.evaluate import evaluate, oracle_name
from auvsim.training.loop import TrainConfig, finetune_by_validation, fit

SEA_TRAIN = [f"snapir{k:02d}" for k in range(1, 8)]


def _row(res, name):
    r = res["results"]
    ls = next(k for k in r if k.startswith("least squares"))
    return {
        "model": r[name]["rmse"],
        "model_xyz": r[name]["rmse_xyz"],
        "ls": r[ls]["rmse"],
        "ls_window": res["ls_window"],
        "ls_oracle": r[oracle_name(res["ls_oracle_window"])]["rmse"],
        "ls_oracle_window": res["ls_oracle_window"],
        "zero": r["zero"]["rmse"],
        "windows": res["windows"],
    }


def _run_protocol(syn, sea) -> str:
    """The run's protocol, from its sea file (importers.align.protocol); a synthetic set of the other
    protocol is an error (the main job pairs the aligned sea data with the synthetic set aligned by
    its known latencies: `auvsim align --data SYN.h5 --known-latency --out SYN_aligned.h5`)."""
    p_sea, p_syn = protocol(sea), protocol(syn)
    if p_sea != p_syn:
        raise ValueError(
            f"--sea is {p_sea} but --synthetic is {p_syn}: use both as recorded, or both aligned "
            "(auvsim align; the synthetic set with --known-latency)"
        )
    return p_sea


def run(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = []
    syn, sea = open_dataset(args.synthetic), open_dataset(args.sea)
    sea_protocol = _run_protocol(syn, sea)
    for seed in args.seeds:
        tag = f"{args.label}_s{seed}"
        pre = CNNLSTMEstimator(CNNLSTMConfig(window=args.window), name="pretrained", seed=seed)
        tr, va = train_val(syn, args.window, args.label, seed=seed, label_source=args.label_source)
        fit(
            pre,
            tr,
            va,
            TrainConfig(seed=seed, epochs=args.epochs),
            out / f"pretrain_{tag}",
            progress=False,
            extra={"label": args.label},
        )
        res = evaluate(syn, [pre], "test", args.label, names=["pretrained"], label_source=args.label_source)
        results.append({"experiment": "synthetic", "label": args.label, "seed": seed, **_row(res, "pretrained")})
        res = evaluate(sea, [pre], "test", args.label, names=["pretrained"])
        results.append({"experiment": "sea/sim-only", "label": args.label, "seed": seed, **_row(res, "pretrained")})
        sizes = (1, 3, 7) if args.efficiency else (7,)
        for n in sizes:
            tids = SEA_TRAIN[:n]
            tr, va = train_val(sea, args.window, args.label, tids, augmentation=Augmentation(copies=1), seed=seed)
            scratch = CNNLSTMEstimator(CNNLSTMConfig(window=args.window), name="sea-only", seed=seed)
            fit(
                scratch,
                tr,
                va,
                TrainConfig(seed=seed, epochs=args.epochs),
                out / f"sea_{n}_{tag}",
                progress=False,
                extra={"label": args.label},
            )
            tuned, lr = finetune_by_validation(
                out / f"pretrain_{tag}" / "model.pt", tr, va, seed, args.epochs, out / f"finetune_{n}_{tag}", args.label
            )
            res = evaluate(
                sea, [scratch, tuned], "test", args.label, ls_train_trajectories=tids, names=["sea-only", "fine-tuned"]
            )
            exp = "sea" if n == 7 else "efficiency"
            results.append(
                {
                    "experiment": f"{exp}/sea-only",
                    "label": args.label,
                    "seed": seed,
                    "n_train": n,
                    **_row(res, "sea-only"),
                }
            )
            results.append(
                {
                    "experiment": f"{exp}/fine-tuned",
                    "label": args.label,
                    "seed": seed,
                    "n_train": n,
                    "finetune_lr": lr,
                    **_row(res, "fine-tuned"),
                }
            )
            print(json.dumps(results[-2:]), flush=True)
    for r in results:
        r["label_source"] = args.label_source
        r["protocol"] = sea_protocol
    path = out / f"results_{args.label}.json"
    path.write_text(jsonio.dumps(results, indent=2))
    print(f"wrote {path}")


def load_results(folder, tool: str = "experiments.paper_split") -> list:
    """All result rows of a run folder: its results_*.json and those of its sub-folders."""
    rows = []
    for p in sorted(Path(folder).glob("**/results_*.json")):
        rows += json.loads(p.read_text())
    if not rows:
        raise FileNotFoundError(f"{folder}: no results_*.json (run `python -m {tool} run` first)")
    return rows


def _protocol(row) -> str:
    return row.get("protocol", "as recorded")  # runs from before the aligned protocol


def _oracle(rs) -> str:
    """The oracle least-squares cell of rows (mean, windows), or – for runs that did not record it."""
    if any("ls_oracle" not in r for r in rs):
        return "–"
    w = sorted({r["ls_oracle_window"] for r in rs})
    return f"{np.mean([r['ls_oracle'] for r in rs]):.4f} (N={','.join(map(str, w))})"


def _table(rows) -> str:
    groups = {}
    for r in rows:
        key = (
            r["experiment"]
            if not r["experiment"].startswith("efficiency") and r.get("n_train", 7) == 7
            else f"{r['experiment'].split('/')[1]} (n={r['n_train']})",
            r["label"],
            _protocol(r),
        )
        groups.setdefault(key, []).append(r)
    lines = [
        "| experiment | label | protocol | CNN-LSTM RMSE | least squares | LS oracle (test-chosen) | zero | seeds "
        "| test windows |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for (exp, label, prot), rs in groups.items():
        m = np.array([r["model"] for r in rs])
        ls = np.array([r["ls"] for r in rs])
        z = np.array([r["zero"] for r in rs])
        lsw = sorted({r["ls_window"] for r in rs})
        lines.append(
            f"| {exp} | {label} | {prot} | {m.mean():.4f} ± {m.std():.4f} | {ls.mean():.4f} (N={','.join(map(str, lsw))})"
            f" | {_oracle(rs)} | {z.mean():.4f} | {','.join(str(r['seed']) for r in rs)} | {rs[0]['windows']} |"
        )
    return "\n".join(lines)


def _mean_std(rows, exp, label, n=7):
    v = np.array(
        [
            r["model"]
            for r in rows
            if r["experiment"].partition("/")[2] == exp
            and r["label"] == label
            and r.get("n_train", 7) == n
            and r["experiment"].partition("/")[0] in ("sea", "efficiency")
        ]
    )
    return (float(v.mean()), float(v.std()), len(v)) if len(v) else None


def comparison(folders, names) -> str:
    """Before/after table: the sea results of each folder's runs side by side, one table per protocol
    (least squares and zero differ between protocols, so folders are compared within one only)."""
    data = [load_results(f) for f in folders]
    tables = []
    for prot in ("as recorded", "aligned"):
        keep = [(rows, n) for rows, n in zip(data, names) if any(_protocol(r) == prot for r in rows)]
        if keep:
            rows_p = [[r for r in rows if _protocol(r) == prot] for rows, _ in keep]
            tables.append(f"**{prot}**\n\n" + _comparison(rows_p, [n for _, n in keep]))
    return "\n\n".join(tables)


def _comparison(data, names) -> str:
    lines = [
        "| label | model (Snapir 8–10) | sea trajectories | " + " | ".join(names) + " | least squares | zero |",
        "| --- | --- | --- | " + " --- |" * len(names) + " --- | --- |",
    ]
    for label in ("vdot_b", "a_inertial_b"):
        for exp, ns in (("sim-only", (7,)), ("sea-only", (1, 3, 7)), ("fine-tuned", (1, 3, 7))):
            for n in ns:
                cells = []
                ref = None
                for rows in data:
                    if exp == "sim-only":
                        v = np.array(
                            [r["model"] for r in rows if r["experiment"] == "sea/sim-only" and r["label"] == label]
                        )
                        ms = (float(v.mean()), float(v.std()), len(v)) if len(v) else None
                        match = [r for r in rows if r["experiment"] == "sea/sim-only" and r["label"] == label]
                    else:
                        ms = _mean_std(rows, exp, label, n)
                        match = [
                            r
                            for r in rows
                            if r["experiment"].endswith(exp) and r["label"] == label and r.get("n_train", 7) == n
                        ]
                    cells.append(f"{ms[0]:.4f} ± {ms[1]:.4f} (n={ms[2]})" if ms else "–")
                    ref = ref or (match[0] if match else None)
                if ref is None:
                    continue
                lines.append(
                    f"| {label} | {exp} | {0 if exp == 'sim-only' else n} | "
                    + " | ".join(cells)
                    + f" | {ref['ls']:.4f} (N={ref['ls_window']}) | {ref['zero']:.4f} |"
                )
    return "\n".join(lines)


def report(args) -> str:
    folders = args.out
    names = args.names or [Path(f).name for f in folders]
    if len(names) != len(folders):
        raise ValueError(f"--names: {len(names)} names for {len(folders)} folders")
    parts = []
    for f, n in zip(folders, names):
        parts.append(f"## {n}\n\n{_table(load_results(f))}")
    if len(folders) > 1:
        parts.insert(
            0,
            "## Side by side (mean ± std over seeds; least squares window chosen on the same "
            "training trajectories)\n\n" + comparison(folders, names),
        )
    text = "\n\n".join(parts)
    if args.write:
        cmd = (
            "python -m experiments.paper_split report --out "
            + " ".join(folders)
            + (" --names " + " ".join(shlex.quote(n) for n in names) if args.names else "")
            + (f" --title {shlex.quote(args.title)}" if args.title != "Experiments" else "")
            + f" --write {args.write}"
        )
        Path(args.write).write_text(
            f"# {args.title}\n\nWritten by `{cmd}` from the runs listed in "
            f"each folder's results_*.json. Vector RMSE in m/s², body FRD.\n\n"
            f"{args.preamble or ''}{text}\n"
        )
    print(text)
    return text


def main(argv=None):
    ap = console.parser(prog="auvsim experiments")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("run")
    p.add_argument("--synthetic", required=True)
    p.add_argument("--sea", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--label", default="vdot_b")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--window", type=int, default=10)
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--efficiency", action="store_true", help="also train on 1 and 3 sea trajectories")
    p.add_argument(
        "--label-source",
        default=DEFAULT_LABEL_SOURCE,
        choices=LABEL_SOURCES,
        help="synthetic labels: central_difference (computed like the sea labels; default) or "
        "stored (the dynamics' instantaneous accelerations)",
    )
    p = sub.add_parser("report")
    p.add_argument("--out", required=True, nargs="+", help="one or more run folders")
    p.add_argument("--names", nargs="+", help="column names for the folders (default: folder names)")
    p.add_argument("--write", help="also write the tables to this markdown file")
    p.add_argument("--preamble", default="", help="text placed before the tables in --write")
    p.add_argument("--title", default="Experiments", help="the heading of the --write file")
    args = ap.parse_args(argv)
    try:
        run(args) if args.cmd == "run" else report(args)
    except (DatasetError, FileNotFoundError, ValueError) as exc:
        return console.error("experiments", exc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
