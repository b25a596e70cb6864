"""The main job: synthetic data -> pre-train -> evaluate -> (Snapir found) fine-tune -> evaluate.

    python -m train.pipeline --out out/pipeline [--sea ../shared/data/snapir_akit] [--trajectories 16]

Steps, all seeded (seed 0), label d/dt of body velocity unless --label:
  0. simulate the default mission and plot it (auvsim.pictures.mission_plot);
  1. generate a synthetic dataset from the `snapir_calibrated` preset (default 16 × 400 s;
     --preset paper for the uncalibrated DVL);
  2. pre-train the CNN-LSTM on its train split (val split for early stopping), with the
     labels computed by central differences at the DVL rate as the sea labels are
     (--label-source stored: the dynamics' instantaneous accelerations);
  3. evaluate on its test split beside the zero predictor and least squares;
  4. if the Snapir data is found: import it (1–7 train, 8–10 test), train a
     sea-only model, fine-tune the pre-trained one (labels renormalised, learning
     rate chosen by validation loss), fine-tune the hybrid (auvsim.estimation.hybrid: least
     squares plus the correction pre-trained on the synthetic residuals), and
     evaluate all of them and the pre-trained models on 8–10;
  5. print the tables and write OUT/report.md and OUT/report.json.
Checkpoints: OUT/pretrained, OUT/hybrid_pretrained, OUT/sea_only, OUT/finetuned, OUT/hybrid
(each model.pt; `python -m train evaluate --model OUT/hybrid/model.pt ...` reads any of them).
About 3 minutes on 2 CPU cores.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

from auvsim import console, jsonio
from auvsim.data.config import load_preset, validate_config
from auvsim.data.generate import generate
from auvsim.data.labels import DEFAULT_LABEL_SOURCE, LABEL_SOURCES
from auvsim.data.reader import DatasetError, open_dataset
from auvsim.estimation.cnn_lstm import CNNLSTMConfig, CNNLSTMEstimator
from auvsim.estimation.least_squares import select_ls_window
from auvsim.importers.snapir import import_snapir
from auvsim.pictures import mission_plot as demo

from .data import Augmentation, train_val
from .evaluate import evaluate, save, table
from .experiments import finetune_by_validation
from .hybrid import fit_hybrid
from .loop import TrainConfig, fit

DEFAULT_SEA = Path(__file__).resolve().parents[2] / "shared" / "data" / "snapir_akit"

LOG = console.logger("demo")


def main(argv=None) -> int:
    ap = console.parser(prog="python -m train.pipeline", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/pipeline")
    ap.add_argument("--sea", default=str(DEFAULT_SEA), help="Snapir A-KIT folder (skipped if absent)")
    ap.add_argument("--trajectories", type=int, default=16)
    ap.add_argument("--duration", type=float, default=400.0)
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--label", default="vdot_b", choices=["vdot_b", "a_inertial_b"])
    ap.add_argument(
        "--label-source",
        default=DEFAULT_LABEL_SOURCE,
        choices=LABEL_SOURCES,
        help="synthetic labels: central_difference (as the sea labels are computed; default) "
        "or stored (the dynamics' instantaneous accelerations)",
    )
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--preset",
        default="snapir_calibrated",
        help="dataset preset of the synthetic data (default: the paper preset with the DVL "
        "calibrated to Snapir 1-7; docs/preset_comparison.md)",
    )
    ap.add_argument("--seed", type=int, default=0, help="dataset and training seed")
    args = ap.parse_args(argv)
    try:
        return run(args)
    except (DatasetError, FileNotFoundError, ValueError) as exc:
        print(f"pipeline: error: {exc}", file=sys.stderr)
        return 2


def run(args) -> int:
    cfg = load_preset(args.preset)
    cfg["dataset"].update(trajectories=args.trajectories, duration_s=args.duration, seed=args.seed)
    validate_config(cfg)  # bad overrides stop here, before anything runs
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    seed = args.seed
    report = {"label": args.label, "synthetic_label_source": args.label_source, "seed": seed, "preset": args.preset}
    tables = []

    LOG.info("0. default mission")
    demo.main(["--out", str(out / "mission")])

    LOG.info(f"1. synthetic dataset ({args.preset} preset)")
    syn_path = out / "synthetic.h5"
    report["generate"] = generate(cfg, syn_path, workers=args.workers, overwrite=True)
    LOG.info(json.dumps(report["generate"]))

    LOG.info("2. pre-train on synthetic")
    window = CNNLSTMConfig().window
    with open_dataset(syn_path) as syn:
        tr, va = train_val(syn, window, args.label, seed=seed, label_source=args.label_source)
        pre = CNNLSTMEstimator(CNNLSTMConfig(), name="pretrained (sim)")
        report["pretrain"] = _hist(
            fit(
                pre, tr, va, TrainConfig(epochs=args.epochs, seed=seed), out / "pretrained", extra={"label": args.label}
            )
        )
        ls_syn = select_ls_window(tr.X, tr.t, tr.valid, tr.y).window
        hyb_pre = fit_hybrid(tr, va, ls_syn, seed, args.epochs, window=window, name="hybrid (sim)")
        (out / "hybrid_pretrained").mkdir(exist_ok=True)
        hyb_pre.save(out / "hybrid_pretrained" / "model.pt", label=args.label)
        report["hybrid_pretrain"] = {"ls_window": ls_syn, **_hist(hyb_pre.history)}
        LOG.info("3. evaluate on the synthetic test split")
        res = evaluate(syn, [pre, hyb_pre], "test", args.label, label_source=args.label_source)
        save(res, out / "eval_synthetic")
        tables.append(("synthetic test", table(res)))
        report["synthetic_test"] = res["results"]

    sea = Path(args.sea)
    if (sea / "Trajectory1").exists():
        LOG.info("4. Snapir sea data: import, sea-only, fine-tune, evaluate on 8-10")
        # imported from the folder each run into a temporary directory outside the repository and
        # removed after the job: no copy of the sea data is kept
        tmp_dir = tempfile.TemporaryDirectory(prefix="auvsim-sea-")
        sea_path = Path(tmp_dir.name) / "snapir.h5"
        import_snapir(sea, sea_path, overwrite=True)
        with tmp_dir, open_dataset(sea_path) as ds:
            tr, va = train_val(ds, window, args.label, augmentation=Augmentation(copies=1), seed=seed)
            scratch = CNNLSTMEstimator(CNNLSTMConfig(), name="sea-only")
            report["sea_only"] = _hist(
                fit(
                    scratch,
                    tr,
                    va,
                    TrainConfig(epochs=args.epochs, seed=seed),
                    out / "sea_only",
                    extra={"label": args.label},
                )
            )
            tuned, lr = finetune_by_validation(
                out / "pretrained" / "model.pt", tr, va, seed, args.epochs, out / "finetuned", args.label
            )
            tuned.name = "pretrained + fine-tuned"
            report["finetune"] = {"lr_chosen_by_validation": lr, **_hist(tuned.checkpoint_history)}
            ls_sea = select_ls_window(tr.X, tr.t, tr.valid, tr.y).window
            hyb = fit_hybrid(
                tr,
                va,
                ls_sea,
                seed,
                args.epochs,
                init=out / "hybrid_pretrained" / "model.pt",
                window=window,
                name="hybrid, fine-tuned",
            )
            (out / "hybrid").mkdir(exist_ok=True)
            hyb.save(out / "hybrid" / "model.pt", label=args.label)
            report["hybrid_finetune"] = {"ls_window": ls_sea, "lr_chosen_by_validation": hyb.lr, **_hist(hyb.history)}
            res = evaluate(
                ds,
                [pre, hyb_pre, scratch, tuned, hyb],
                "test",
                args.label,
                names=[
                    "pretrained (sim only)",
                    "hybrid (sim only)",
                    "sea-only",
                    "pretrained + fine-tuned",
                    "hybrid, fine-tuned",
                ],
            )
            save(res, out / "eval_sea")
            tables.append(("Snapir test (trajectories 8-10)", table(res)))
            report["sea_test"] = res["results"]
    else:
        LOG.info(f"4. skipped: no Snapir data at {sea}")
    report["wall_s"] = round(time.perf_counter() - t0, 1)
    text = "\n\n".join(f"### {name}\n\n```\n{t}\n```" for name, t in tables)
    recipe = (
        f"Recipe: synthetic pre-training set `{args.preset}` ({args.trajectories} x {args.duration:g} s, labels "
        f"{'by central differences at the DVL rate, as the sea labels' if args.label_source == 'central_difference' else 'as stored'}); "
        "the paper's CNN-LSTM pre-trained on it and fine-tuned on Snapir 1-7 (learning rate by validation loss); "
        "the hybrid (least squares with its window chosen on the training data, plus a bounded correction that "
        "fades outside its training range) pre-trained on the synthetic residuals and fine-tuned the same way. "
        "Cross-validated comparison: docs/crossval.md."
    )
    (out / "report.md").write_text(
        f"# auvsim pipeline (preset {args.preset}, seed {seed}, label {args.label})\n\n"
        f"Made by `python -m train.pipeline --out {out} --preset {args.preset} --seed {seed}`"
        f" in {report['wall_s']:.0f} s.\n\n{recipe}\n\n{text}\n\n{_figures(out)}\n"
    )
    (out / "report.json").write_text(jsonio.dumps(report, indent=2))
    print()
    for name, t in tables:
        print(f"--- {name}\n{t}\n")
    print(f"total {report['wall_s']} s; wrote {out / 'report.md'}")
    return 0


def _figures(out: Path) -> str:
    """Markdown links to the figures the job wrote, relative to OUT."""
    found = sorted(p.relative_to(out) for p in out.glob("*/*.png"))
    return "\n".join(f"![{p.parent}: {p.stem}]({p.as_posix()})" for p in found)


def _hist(h):
    return {k: h[k] for k in ("best_epoch", "windows_train", "windows_val", "windows_per_s") if k in h} | {
        "best_val_loss": min(h["val_loss"]),
        "epochs_run": len(h["val_loss"]),
    }


if __name__ == "__main__":
    sys.exit(main())
