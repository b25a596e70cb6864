"""Compare main-job runs over seeds: `python -m experiments.preset_comparison DIR... --out FILE.md`.

Reads each run's OUT/report.json (from `python -m auvsim.training.pipeline --out OUT --preset P --seed S`)
and writes a markdown table of the Snapir 8-10 test RMSE (vdot_b, m/s²) per preset and scoring
protocol (as recorded; aligned: every trajectory's DVL timing corrected by its own calibrated
latency): mean ± std over seeds of the sim-only, sea-only and fine-tuned CNN-LSTM, linear filter
and hybrid beside zero, least squares (window chosen on 1-7) and the oracle window (chosen on 8-10) on the
same windows, and the job's wall time. The table names the commands that made the runs.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from auvsim import console
from auvsim.training.recipe import ROWS, row_key


def main(argv=None) -> int:
    ap = console.parser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="pipeline output folders")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    by = defaultdict(lambda: defaultdict(list))
    cmds = []
    for d in args.runs:
        p = Path(d) / "report.json"
        if not p.exists():
            print(f"preset_comparison: error: {p} does not exist", file=sys.stderr)
            return 2
        r = json.loads(p.read_text())
        preset = r.get("preset", "paper")
        cmds.append(f"python -m auvsim.training.pipeline --out {d} --preset {preset} --seed {r['seed']}")
        # a report of the two-protocol job (auvsim/training/recipe.py), or an older one: as recorded only
        protocols = r.get("protocols") or {"as recorded": {"sea_test": r["sea_test"]}}
        for protocol, pr in protocols.items():
            col = f"{preset}, {protocol}"
            by[col]["wall_s"].append(r.get("wall_s", float("nan")))
            for name, res in pr.get("sea_test", {}).items():
                by[col][row_key(name)].append(res["rmse"])
    presets = list(by)  # in the order the runs name them
    lines = [
        "# Main job by preset and protocol (Snapir 8-10, vdot_b RMSE m/s², mean ± std over seeds)",
        "",
        "Made by `python -m experiments.preset_comparison " + " ".join(args.runs) + f" --out {args.out}` from:",
        "",
    ]
    lines += [f"    {c}" for c in cmds] + [
        "",
        "| estimator | " + " | ".join(presets) + " |",
        "| --- |" + " --- |" * len(presets),
    ]
    for label, key in ROWS:
        cells = []
        for p in presets:
            v = np.array(by[p].get(key, []))
            cells.append(f"{v.mean():.4f} ± {v.std():.4f} (n={len(v)})" if len(v) else "-")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines.append(
        "| wall time of the whole job [s] | "
        + " | ".join(f"{np.mean(by[p]['wall_s']):.0f} (max {np.max(by[p]['wall_s']):.0f})" for p in presets)
        + " |"
    )
    lines += [
        "",
        "*As recorded*: the files as they are (the sea DVL leads its labels by 0.5-1.5 s, differently per",
        "recording, so these scores also measure how well a window's timing matches that lead). *Aligned*:",
        "each trajectory's DVL moved by its own calibrated latency (`auvsim calibrate` on that 400 s",
        "trajectory alone, then `auvsim align`; one number per trajectory, 8-10 included), models trained",
        "and selected on aligned 1-7. The oracle window is chosen on the test trajectories themselves:",
        "no estimator could choose it; it shows how much of a least-squares score is timing.",
        "The linear filter (auvsim/estimation/linear_filter.py) is least squares with its gains and lags fitted",
        "to the labels on the training trajectories (ridge towards the synthetic filter's gains when fine-tuned,",
        "chosen on validation windows); the hybrid is that filter plus the bounded CNN-LSTM correction.",
    ]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
