"""The main job's training recipe for one scoring protocol: pre-train on a synthetic file, fine-tune on a
sea file, evaluate on both test splits.

A protocol is the pair of files it reads: *as recorded* (the synthetic set and the
sea import as they are) or *aligned* (both with each trajectory's DVL timing
corrected by `auvsim align`). Steps, all seeded, one torch thread:
  1. on the synthetic train split: fit the linear filter (estimation/linear_filter.py: lags
     and ridge chosen on the validation split), pre-train the CNN-LSTM, and pre-train the
     hybrid (that linear filter as its core, plus a bounded correction);
  2. evaluate them on the synthetic test split beside zero and least squares;
  3. with a sea file: fit a sea-only linear filter and fine-tune the synthetic one (ridge
     towards its gains, chosen on validation windows; both without augmentation), train a
     sea-only CNN-LSTM, fine-tune the pre-trained one (learning rate by validation loss),
     fine-tune the hybrid on the fine-tuned filter's residuals, and evaluate all of them and
     the pre-trained models on the sea test split (least squares' window chosen on the sea
     train split; the oracle window, chosen on the test split, beside it).
Labels and scores: vdot_b or a_inertial_b in body FRD, RMSE in m/s².
Checkpoints: OUT/{pretrained,hybrid_pretrained,sea_only,finetuned,hybrid}/model.pt and the
linear filters OUT/{linear_pretrained,linear_sea_only,linear_finetuned}/filter.json.
`run_recipe` takes and returns plain data, so the main job runs the protocols side by side,
one process each.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from auvsim.data.reader import open_dataset
from auvsim.estimation.cnn_lstm import CNNLSTMConfig, CNNLSTMEstimator
from auvsim.estimation.linear_filter import fit_linear_filter

from .data import Augmentation, train_val
from .evaluate import evaluate, save, table
from .hybrid import fit_hybrid
from .loop import TrainConfig, finetune_by_validation, fit

#: the scoring protocols of sea data: the files as recorded, and with their DVL timing aligned
PROTOCOLS = ("as recorded", "aligned")
SEA_NAMES = [
    "pretrained (sim only)",
    "hybrid (sim only)",
    "linear filter (sim only)",
    "sea-only",
    "linear filter, sea only",
    "pretrained + fine-tuned",
    "linear filter, fine-tuned",
    "hybrid, fine-tuned",
]


def run_recipe(job: dict) -> dict:
    """job: {"protocol", "synthetic", "sea" (path or None), "out", "label", "label_source", "seed",
    "epochs", optional "sea_title"}; returns {"report": {...}, "tables": [(title, text), ...]}."""
    out, seed, label, epochs = Path(job["out"]), job["seed"], job["label"], job["epochs"]
    out.mkdir(parents=True, exist_ok=True)
    window = CNNLSTMConfig().window
    report, tables = {"protocol": job["protocol"]}, []
    with open_dataset(job["synthetic"]) as syn:
        tr, va = train_val(syn, window, label, seed=seed, label_source=job["label_source"])
        pre = CNNLSTMEstimator(CNNLSTMConfig(), name="pretrained (sim)")
        report["pretrain"] = _hist(
            fit(pre, tr, va, TrainConfig(epochs=epochs, seed=seed), out / "pretrained", False, extra={"label": label})
        )
        lin_pre, report["linear_pretrain"] = fit_linear_filter(tr, va, name="linear filter (sim)")
        _save_filter(lin_pre, out / "linear_pretrained", label)
        hyb_pre = fit_hybrid(tr, va, lin_pre, seed, epochs, window=window, name="hybrid (sim)")
        (out / "hybrid_pretrained").mkdir(exist_ok=True)
        hyb_pre.save(out / "hybrid_pretrained" / "model.pt", label=label)
        report["hybrid_pretrain"] = _hist(hyb_pre.history)
        res = evaluate(syn, [pre, hyb_pre, lin_pre], "test", label, label_source=job["label_source"])
        save(res, out / "eval_synthetic")
        tables.append((f"synthetic test, {job['protocol']}", table(res)))
        report["synthetic_test"] = res["results"]
    if job.get("sea"):
        with open_dataset(job["sea"]) as ds:
            # the linear filters on the windows as they are: added noise would bias their gains to zero
            tr0, va0 = train_val(ds, window, label, seed=seed)
            lin_sea, report["linear_sea_only"] = fit_linear_filter(tr0, va0, name="linear filter, sea only")
            lin_ft, report["linear_finetune"] = fit_linear_filter(
                tr0, va0, prior=lin_pre, name="linear filter, fine-tuned"
            )
            _save_filter(lin_sea, out / "linear_sea_only", label)
            _save_filter(lin_ft, out / "linear_finetuned", label)
            tr, va = train_val(ds, window, label, augmentation=Augmentation(copies=1), seed=seed)
            scratch = CNNLSTMEstimator(CNNLSTMConfig(), name="sea-only")
            report["sea_only"] = _hist(
                fit(
                    scratch,
                    tr,
                    va,
                    TrainConfig(epochs=epochs, seed=seed),
                    out / "sea_only",
                    False,
                    extra={"label": label},
                )
            )
            tuned, lr = finetune_by_validation(
                out / "pretrained" / "model.pt", tr, va, seed, epochs, out / "finetuned", label
            )
            report["finetune"] = {"lr_chosen_by_validation": lr, **_hist(tuned.checkpoint_history)}
            hyb = fit_hybrid(
                tr, va, lin_ft, seed, epochs, init=out / "hybrid_pretrained" / "model.pt", window=window, name="hybrid"
            )
            (out / "hybrid").mkdir(exist_ok=True)
            hyb.save(out / "hybrid" / "model.pt", label=label)
            report["hybrid_finetune"] = {"lr_chosen_by_validation": hyb.lr, **_hist(hyb.history)}
            models = [pre, hyb_pre, lin_pre, scratch, lin_sea, tuned, lin_ft, hyb]
            res = evaluate(ds, models, "test", label, names=SEA_NAMES)
            save(res, out / "eval_sea")
            title = job.get("sea_title", "Snapir test (trajectories 8-10)")
            tables.append((f"{title}, {job['protocol']}", table(res)))
            report["sea_test"] = res["results"]
            report["sea_ls_window"] = res["ls_window"]
            report["sea_ls_oracle_window"] = res["ls_oracle_window"]
    return {"report": report, "tables": tables}


def _save_filter(f, folder: Path, label: str) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    f.save(folder / "filter.json", label=label)


def run_protocols(files: dict, outs: dict, **common) -> dict:
    """The recipe once per protocol, side by side in spawned processes (one torch thread each): files
    {protocol: (synthetic path, sea path or None)}, outs {protocol: folder}, common: the other job keys
    (run_recipe). Returns {protocol: run_recipe's answer}, in PROTOCOLS order."""
    jobs = [
        {"protocol": p, "synthetic": str(files[p][0]), "sea": files[p][1] and str(files[p][1]), "out": str(outs[p])}
        | common
        for p in PROTOCOLS
    ]
    with ProcessPoolExecutor(len(jobs), mp_context=multiprocessing.get_context("spawn")) as pool:
        return dict(zip(PROTOCOLS, pool.map(run_recipe, jobs)))


#: the rows of a sea table across runs: (label, result name or the start of one), for the reports
ROWS = [
    ("zero", "zero"),
    ("least squares, window chosen on training", "least squares"),
    ("least squares, oracle window (chosen on test)", "LS oracle"),
    ("sim only", "pretrained (sim only)"),
    ("hybrid, sim only", "hybrid (sim only)"),
    ("linear filter, sim only", "linear filter (sim only)"),
    ("sea only", "sea-only"),
    ("linear filter, sea only", "linear filter, sea only"),
    ("fine-tuned", "pretrained + fine-tuned"),
    ("linear filter, fine-tuned", "linear filter, fine-tuned"),
    ("hybrid, fine-tuned", "hybrid, fine-tuned"),
]


def row_key(name: str) -> str:
    """The ROWS key of a result name (least squares and the oracle carry their window in the name)."""
    return next((k for k in ("least squares", "LS oracle") if name.startswith(k)), name)


def _hist(h):
    return {k: h[k] for k in ("best_epoch", "windows_train", "windows_val", "windows_per_s") if k in h} | {
        "best_val_loss": min(h["val_loss"]),
        "epochs_run": len(h["val_loss"]),
    }
