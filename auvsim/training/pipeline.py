"""The main job: synthetic data -> pre-train -> evaluate -> (Snapir found) fine-tune -> evaluate.

    python -m auvsim.training.pipeline --out out/pipeline [--sea ../shared/data/snapir_akit] [--trajectories 16]

Steps, all seeded (seed 0), label d/dt of body velocity unless --label:
  0. simulate the default mission and plot it (auvsim.pictures.mission_plot);
  1. generate a synthetic dataset from the `snapir_calibrated` preset (default 16 × 400 s;
     --preset paper for the uncalibrated DVL), labels by central differences at the DVL
     rate as the sea labels are (--label-source stored: the dynamics' accelerations), and
     its aligned copy (each trajectory's DVL moved by its known latency);
  2. if the Snapir data is found: import it (1–7 train, 8–10 test), calibrate every
     trajectory on its own (auvsim calibrate) and align each by its own latency (auvsim align);
  3. the two protocols side by side, one process each (auvsim/training/recipe.py): *as recorded* and
     *aligned*, each pre-training the CNN-LSTM and the hybrid on its synthetic set, evaluating
     on the synthetic test split, then (sea data found) training a sea-only model, fine-tuning
     both pre-trained models on 1–7 (learning rate by validation loss) and evaluating all of
     them on 8–10 beside zero, least squares (window chosen on 1–7) and the oracle window;
  4. print the tables and write OUT/report.md and OUT/report.json.
Checkpoints, as recorded: OUT/{pretrained,hybrid_pretrained,sea_only,finetuned,hybrid}/model.pt;
aligned: the same under OUT/aligned/ (`auvsim evaluate --model OUT/hybrid/model.pt ...` reads any).
About 3 minutes on 2 CPU cores.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

from auvsim import console, jsonio
from auvsim.calibration.dvl import CalibrationError, calibrate
from auvsim.data.config import load_preset, validate_config
from auvsim.data.generate import generate
from auvsim.data.labels import DEFAULT_LABEL_SOURCE, LABEL_SOURCES
from auvsim.data.reader import DatasetError
from auvsim.importers.align import AlignError, align_dataset
from auvsim.importers.snapir import import_snapir
from auvsim.pictures import mission_plot as demo

from .recipe import run_protocols

DEFAULT_SEA = Path(__file__).resolve().parents[3] / "shared" / "data" / "snapir_akit"

LOG = console.logger("demo")


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim demo", description=__doc__.splitlines()[0])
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
        help="dataset preset of the synthetic data (snapir_calibrated: the paper preset with the DVL "
        "calibrated to Snapir 1-7; docs/main_job.md)",
    )
    ap.add_argument("--seed", type=int, default=0, help="dataset and training seed")
    args = ap.parse_args(argv)
    try:
        return run(args)
    except (DatasetError, CalibrationError, AlignError, FileNotFoundError, ValueError) as exc:
        return console.error("auvsim demo", exc)


def run(args) -> int:
    cfg = load_preset(args.preset)
    cfg["dataset"].update(trajectories=args.trajectories, duration_s=args.duration, seed=args.seed)
    validate_config(cfg)  # bad overrides stop here, before anything runs
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    seed = args.seed
    report = {"label": args.label, "synthetic_label_source": args.label_source, "seed": seed, "preset": args.preset}

    LOG.info("0. default mission")
    demo.main(["--out", str(out / "mission")])

    LOG.info(f"1. synthetic dataset ({args.preset} preset)")
    syn_path = out / "synthetic.h5"
    report["generate"] = generate(cfg, syn_path, workers=args.workers, overwrite=True)
    LOG.info(json.dumps(report["generate"]))
    # the aligned protocol's synthetic set: each trajectory's DVL moved by its own (known) latency
    align_dataset(syn_path, out / "synthetic_aligned.h5", known_latency=True, overwrite=True)

    sea = Path(args.sea)
    # the sea data is imported from the folder each run into a temporary directory outside the
    # repository and removed after the job: no copy of it is kept
    with tempfile.TemporaryDirectory(prefix="auvsim-sea-") as tmp:
        sea_files = {"as recorded": None, "aligned": None}
        if (sea / "Trajectory1").exists():
            LOG.info("2. Snapir sea data: import (1-7 train, 8-10 test), calibrate each trajectory, align")
            sea_files, latency = sea_protocol_files(sea, Path(tmp), out / "sea_calibration", "auvsim demo (step 2)")
            report["sea_latency_s"] = latency
        else:
            LOG.info(f"2. skipped: no Snapir data at {sea}")
        LOG.info("3. both protocols side by side: pre-train, fine-tune, evaluate (one process each)")
        done = run_protocols(
            {
                "as recorded": (syn_path, sea_files["as recorded"]),
                "aligned": (out / "synthetic_aligned.h5", sea_files["aligned"]),
            },
            {"as recorded": out, "aligned": out / "aligned"},
            label=args.label,
            label_source=args.label_source,
            seed=seed,
            epochs=args.epochs,
        )
    tables = [t for d in done.values() for t in d["tables"]]
    report["protocols"] = {p: d["report"] for p, d in done.items()}
    report["wall_s"] = round(time.perf_counter() - t0, 1)
    text = "\n\n".join(f"### {name}\n\n```\n{t}\n```" for name, t in tables)
    (out / "report.md").write_text(
        f"# auvsim pipeline (preset {args.preset}, seed {seed}, label {args.label})\n\n"
        f"Made by `python -m auvsim.training.pipeline --out {out} --preset {args.preset} --seed {seed}`"
        f" in {report['wall_s']:.0f} s.\n\n{_recipe(args, report)}\n\n{text}\n\n{_figures(out)}\n"
    )
    (out / "report.json").write_text(jsonio.dumps(report, indent=2))
    print()
    for name, t in tables:
        print(f"--- {name}\n{t}\n")
    print(f"total {report['wall_s']} s; wrote {out / 'report.md'}")
    return 0


def sea_protocol_files(sea, folder: Path, calibration_out: Path, command: str) -> tuple[dict, dict]:
    """The Snapir folder `sea` imported (1-7 train, 8-10 test) into `folder` as recorded and aligned:
    every trajectory calibrated on its own (auvsim calibrate, written to calibration_out) and moved
    by its own latency (auvsim align). Returns ({protocol: path}, {trajectory: latency [s]})."""
    files = {"as recorded": folder / "snapir.h5", "aligned": folder / "snapir_aligned.h5"}
    import_snapir(sea, files["as recorded"], overwrite=True)
    cal = calibrate(files["as recorded"], calibration_out, command=command)
    return files, align_dataset(files["as recorded"], files["aligned"], cal)["latency_s"]


def _recipe(args, report) -> str:
    labels = (
        "by central differences at the DVL rate, as the sea labels"
        if args.label_source == "central_difference"
        else "as stored"
    )
    text = (
        f"Recipe: synthetic pre-training set `{args.preset}` ({args.trajectories} x {args.duration:g} s, labels "
        f"{labels}); the paper's CNN-LSTM pre-trained on it and fine-tuned on Snapir 1-7 (learning rate by "
        "validation loss); the linear prediction filter (per-axis gains on the last DVL velocity differences, fitted "
        "to the labels); the hybrid (that filter plus a bounded correction that fades outside its training range, "
        "the share of the correction kept per axis the least that any validation trajectory supports) pre-trained "
        "on the synthetic "
        "residuals and fine-tuned the same way. Least squares' window is chosen on the training trajectories; the `LS oracle` row is the "
        "window that would have been best on the test trajectories themselves (no estimator can choose it)."
    )
    if "sea_latency_s" in report:
        lat = ", ".join(f"{k.removeprefix('snapir')}: {v:+.2f}" for k, v in report["sea_latency_s"].items())
        text += (
            "\n\nTwo protocols. *As recorded*: the files as they are; the sea DVL leads its labels by 0.5-1.5 s, "
            "differently per recording, so a score also measures how well a window's timing matches that lead. "
            "*Aligned*: every trajectory's DVL moved by its own calibrated latency (`auvsim calibrate` on that "
            "400 s trajectory alone, then `auvsim align`; the synthetic set by its known latencies), models trained "
            "and selected on aligned 1-7 only, and scored on aligned 8-10 (checkpoints under `aligned/`). "
            f"The latencies, one number per 400 s trajectory [s]: {lat}."
        )
    return text


def _figures(out: Path) -> str:
    """Markdown links to the figures the job wrote, relative to OUT."""
    found = sorted(p.relative_to(out) for p in [*out.glob("*/*.png"), *out.glob("aligned/*/*.png")])
    return "\n".join(f"![{p.parent}: {p.stem}]({p.as_posix()})" for p in found)


if __name__ == "__main__":
    sys.exit(main())
