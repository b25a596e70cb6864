"""What moves a training result between runs and machines: `python -m experiments.reproducibility --write docs/reproducibility.md`.

Trains two of the main job's models, seed 0, 30 epochs, and scores them on Snapir 8-10, once
per setting, each in a fresh process: the sea-only CNN-LSTM (Snapir 1-7, validation on the
last 20 % of each trajectory) and the hybrid pre-trained on synthetic data only (a 16 x 400 s
`snapir_calibrated` set made once, the main job's first one), which is scored out of its
training domain. Settings:
  - the reference: one torch thread, the CPU's own kernels (torch picks AVX2 or AVX-512);
  - the same again (must be identical: same seed, thread count and kernels);
  - two torch threads for the sea-only model's training (the reductions split differently);
  - ATEN_CPU_CAPABILITY=default: torch's kernels without vector instructions, as on a CPU
    whose vector unit differs (a stand-in for another machine of the same kind);
  - OPENBLAS_CORETYPE=Prescott: numpy's BLAS/LAPACK kernels without AVX (least squares, which
    the hybrid's residual targets come from, runs through LAPACK).
Reports each model's test RMSE, the sea-only model's largest weight difference from the
reference and whether it is bit-identical. The sea data is imported into a temporary folder.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from auvsim import console

DEFAULT_SEA = Path(__file__).resolve().parents[2] / "shared" / "data" / "snapir_akit"
SETTINGS = [
    ("reference (1 thread, CPU's own kernels)", {}, 1),
    ("the same again", {}, 1),
    ("2 torch threads in training", {}, 2),
    ("ATEN_CPU_CAPABILITY=default (no vector kernels)", {"ATEN_CPU_CAPABILITY": "default"}, 1),
    ("OPENBLAS_CORETYPE=Prescott (numpy BLAS without AVX)", {"OPENBLAS_CORETYPE": "Prescott"}, 1),
]


def train_one(sea_path: str, syn_path: str, out: str, threads: int) -> dict:
    """Train and score both models in this process (called in a fresh one per setting)."""
    import torch

    from auvsim.data.reader import open_dataset
    from auvsim.estimation.cnn_lstm import CNNLSTMConfig, CNNLSTMEstimator
    from auvsim.estimation.least_squares import select_ls_window
    from auvsim.training.data import Augmentation, train_val
    from auvsim.training.evaluate import evaluate
    from auvsim.training.hybrid import fit_hybrid
    from auvsim.training.loop import TrainConfig, fit

    with open_dataset(syn_path) as syn:
        tr, va = train_val(syn, 10, "vdot_b", seed=0)
        # fit_hybrid trains on one thread in every setting (fit_best_lr's TrainConfig)
        ls_window = select_ls_window(tr.X, tr.t, tr.valid, tr.y).window
        hyb = fit_hybrid(tr, va, ls_window, 0, 30, name="hybrid (sim only)")
    with open_dataset(sea_path) as ds:
        tr, va = train_val(ds, 10, "vdot_b", augmentation=Augmentation(copies=1), seed=0)
        est = CNNLSTMEstimator(CNNLSTMConfig(), name="sea-only")
        fit(est, tr, va, TrainConfig(epochs=30, seed=0, threads=threads), Path(out), progress=False)
        torch.set_num_threads(1)
        res = evaluate(ds, [est, hyb], "test", "vdot_b", names=["sea-only", "hybrid (sim only)"])
    return {
        "rmse": res["results"]["sea-only"]["rmse"],
        "rmse_hybrid_sim": res["results"]["hybrid (sim only)"]["rmse"],
        "capability": torch.backends.cpu.get_cpu_capability(),
        "torch": torch.__version__,
    }


def main(argv=None) -> int:
    ap = console.parser(prog="python -m experiments.reproducibility", description=__doc__.splitlines()[0])
    ap.add_argument("--sea", default=str(DEFAULT_SEA), help="Snapir A-KIT folder")
    ap.add_argument("--write", help="markdown file to write (e.g. docs/reproducibility.md)")
    ap.add_argument("--one", nargs=4, metavar=("SEA_H5", "SYN_H5", "OUT", "THREADS"), help=argparse_hidden())
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(train_one(args.one[0], args.one[1], args.one[2], int(args.one[3]))))
        return 0
    import torch

    from auvsim.data.config import load_preset
    from auvsim.data.generate import generate
    from auvsim.importers.snapir import import_snapir

    rows = []
    with tempfile.TemporaryDirectory(prefix="auvsim-sea-") as tmp:
        sea, syn = Path(tmp) / "snapir.h5", Path(tmp) / "synthetic.h5"
        import_snapir(args.sea, sea)
        cfg = load_preset("snapir_calibrated")
        cfg["dataset"].update(trajectories=16, duration_s=400.0, seed=0)
        generate(cfg, syn, workers=2, progress=False)
        for i, (name, env, threads) in enumerate(SETTINGS):
            out = Path(tmp) / f"run{i}"
            cmd = [sys.executable, "-m", __spec__.name, "--one", str(sea), str(syn), str(out), str(threads), "-q"]
            r = subprocess.run(cmd, env={**os.environ, **env}, capture_output=True, text=True, check=False)
            if r.returncode != 0:
                print(f"reproducibility: error: {name}: {r.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
                return 2
            res = json.loads(r.stdout.strip().splitlines()[-1])
            sd = torch.load(out / "model.pt", weights_only=True)["state_dict"]
            if i == 0:
                ref = sd
            diff = max(float((sd[k] - ref[k]).abs().max()) for k in ref)
            same = all(torch.equal(sd[k], ref[k]) for k in ref)
            rows.append((name, res, diff, same))
            print(f"{name}: {res}, max |Δw| {diff:.2e}", flush=True)
    ref, ref_h = rows[0][1]["rmse"], rows[0][1]["rmse_hybrid_sim"]
    lines = [
        "# What moves a training result (sea-only CNN-LSTM, Snapir 1-7 -> 8-10, vdot_b, seed 0)",
        "",
        f"Made by `python -m experiments.reproducibility --write {args.write}` (torch {rows[0][1]['torch']}, "
        "each setting a fresh process).",
        "",
        "| setting | torch kernels | sea-only RMSE 8-10 [m/s²] | vs reference | its max weight difference "
        "| bit-identical | hybrid (sim only) RMSE 8-10 | vs reference |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, res, diff, same in rows:
        lines.append(
            f"| {name} | {res['capability']} | {res['rmse']:.4f} | {100 * (res['rmse'] / ref - 1):+.1f} % "
            f"| {diff:.2e} | {'yes' if same else 'no'} | {res['rmse_hybrid_sim']:.4f} "
            f"| {100 * (res['rmse_hybrid_sim'] / ref_h - 1):+.1f} % |"
        )
    spread = [abs(r[1]["rmse"] / ref - 1) for r in rows] + [abs(r[1]["rmse_hybrid_sim"] / ref_h - 1) for r in rows]
    lines += [
        "",
        f"The same setting twice gives {'the same bits' if rows[1][3] else 'different bits'}. Another thread count "
        f"or kernel set moves the rounding of the first reductions, and the results by up to {100 * max(spread):.1f} % "
        "here; a model scored out of its training domain (sim only) moves most. Numbers from another machine agree "
        "with these to within that and the spread over seeds (docs/main_job.md), not to the digit.",
    ]
    text = "\n".join(lines) + "\n"
    if args.write:
        Path(args.write).write_text(text)
    print(text)
    return 0


def argparse_hidden():
    import argparse

    return argparse.SUPPRESS


if __name__ == "__main__":
    sys.exit(main())
