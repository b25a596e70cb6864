"""Does the synthetic prior help the linear filter when sea data is scarce? Data efficiency on Snapir.

    python -m experiments.linear_prior --runs out/seeds/s0 out/seeds/s1 out/seeds/s2 --write docs/linear_prior.md

For each main-job run (its synthetic linear filters OUT/linear_pretrained/filter.json and
OUT/aligned/linear_pretrained/filter.json, one per protocol) and each n of N_TRAJECTORIES:
SUBSETS subsets of n of Snapir 1-7 (all seven for n = 7; otherwise drawn with the run's seed)
train a sea-only linear filter and the fine-tuned one (ridge towards the synthetic gains, its
weight chosen on validation windows: the last 20 % of each training trajectory), both scored on
8-10 beside least squares (window chosen on the same n trajectories), the zero predictor and the
synthetic filter itself, on the same windows; both protocols (aligned: every trajectory's DVL
moved by its own calibrated latency, as in the main job). vdot_b RMSE, m/s². The sea data is
imported into a temporary folder and removed after the run.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from auvsim import console
from auvsim.data.reader import open_dataset
from auvsim.estimation.linear_filter import LinearFilter, fit_linear_filter
from auvsim.training.data import train_val
from auvsim.training.evaluate import evaluate
from auvsim.training.pipeline import sea_protocol_files

from .regime_folds import DEFAULT_SEA

N_TRAJECTORIES = (1, 2, 3, 7)
SUBSETS = 3
WINDOW = 10
PROTOCOL_DIRS = {"as recorded": "", "aligned": "aligned"}


def score(sea_path, prior: LinearFilter, train: list[str]) -> dict:
    """{row: RMSE} on 8-10 of the sea-only and fine-tuned filters trained on `train`, with zero,
    least squares (window chosen on `train`) and the synthetic filter itself."""
    with open_dataset(sea_path) as ds:
        tr, va = train_val(ds, WINDOW, "vdot_b", trajectories=train)
        sea, _ = fit_linear_filter(tr, va, name="sea only")
        tuned, choice = fit_linear_filter(tr, va, prior=prior, name="fine-tuned")
        prior.name = "synthetic filter"
        res = evaluate(ds, [prior, sea, tuned], "test", "vdot_b", ls_train_trajectories=train)
    rows = {("least squares" if k.startswith("least squares") else k): v["rmse"] for k, v in res["results"].items()}
    return {k: v for k, v in rows.items() if not k.startswith("LS oracle")} | {"ridge": choice["ridge"]}


def run(args) -> int:
    t0 = time.perf_counter()
    results = []
    with tempfile.TemporaryDirectory(prefix="auvsim-sea-") as tmp:
        tmp = Path(tmp)
        files, _ = sea_protocol_files(Path(args.sea), tmp, tmp / "cal", "linear prior: every trajectory on its own")
        for run_dir in map(Path, args.runs):
            seed = json.loads((run_dir / "report.json").read_text())["seed"]
            rng = np.random.default_rng(seed)
            for n in N_TRAJECTORIES:
                picks = (
                    [list(range(1, 8))]
                    if n == 7
                    else [sorted(rng.choice(7, n, replace=False) + 1) for _ in range(SUBSETS)]
                )
                for pick in picks:
                    train = [f"snapir{k:02d}" for k in pick]
                    for protocol, sub in PROTOCOL_DIRS.items():
                        prior = LinearFilter.load(run_dir / sub / "linear_pretrained" / "filter.json")
                        row = score(files[protocol], prior, train)
                        results.append(
                            {"seed": seed, "n": n, "train": [int(k) for k in pick], "protocol": protocol} | row
                        )
    text = report(results, args, time.perf_counter() - t0)
    if args.write:
        Path(args.write).write_text(text)
    print(text)
    return 0


ROWS = ("zero", "least squares", "synthetic filter", "sea only", "fine-tuned")


def report(results, args, wall) -> str:
    seeds = sorted({r["seed"] for r in results})
    lines = [
        "# The linear filter's synthetic prior against sea-only fitting, by number of sea trajectories",
        "",
        f"Made by `python -m experiments.linear_prior --runs {' '.join(args.runs)} --write {args.write}` in "
        f"{wall:.0f} s (main-job runs of seeds {', '.join(map(str, seeds))}). Snapir 8-10, vdot_b RMSE [m/s²], "
        f"mean ± std over seeds and training subsets ({SUBSETS} subsets of n of 1-7 per seed; n = 7: all). "
        "The fine-tuned filter's ridge towards the synthetic gains is chosen on the training trajectories' "
        "validation windows; the last column counts how often a nonzero one (a pull towards the prior) won.",
        "",
    ]
    for protocol in PROTOCOL_DIRS:
        lines += [
            f"## {protocol}",
            "",
            "| n | " + " | ".join(ROWS) + " | fine-tuned / sea only | nonzero ridge chosen |",
        ]
        lines.append("| --- |" + " --- |" * (len(ROWS) + 2))
        for n in N_TRAJECTORIES:
            rs = [r for r in results if r["n"] == n and r["protocol"] == protocol]
            cells = [f"{np.mean([r[k] for r in rs]):.4f} ± {np.std([r[k] for r in rs]):.4f}" for k in ROWS]
            ratio = np.mean([r["fine-tuned"] / r["sea only"] for r in rs])
            nz = sum(r["ridge"] > 0 for r in rs)
            lines.append(f"| {n} | " + " | ".join(cells) + f" | {ratio:.3f} | {nz} of {len(rs)} |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = console.parser(prog="python -m experiments.linear_prior", description=__doc__.splitlines()[0])
    ap.add_argument("--runs", nargs="+", required=True, help="main-job output folders (their synthetic filters)")
    ap.add_argument("--sea", default=str(DEFAULT_SEA), help="Snapir A-KIT folder")
    ap.add_argument("--write", help="markdown file to write (e.g. docs/linear_prior.md)")
    args = ap.parse_args(argv)
    try:
        return run(args)
    except (ValueError, FileNotFoundError, OSError, KeyError) as exc:
        return console.error("linear_prior", exc)


if __name__ == "__main__":
    sys.exit(main())
