"""What the navigation experiments share: the navigation grid run once per seed and condition into
OUT/sSEED/CONDITION/, the results those runs wrote, and the `run` / `report` command line.

navigation_seeds, navigation_information and recursive_training each define their conditions (a
folder name -> the grid overrides, `auvsim stress --set KEY=VALUE`) and their report; this module
runs `auvsim stress --grid navigation` for them and reads the results back, and gives the noise test
their reports share (mean_se, BEYOND_SE).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

#: a mean change counts as beyond noise when it exceeds this many standard errors of its runs
BEYOND_SE = 2.0


def mean_se(d) -> tuple[float, float]:
    """The mean of the values d and its standard error (sample standard deviation over √n; NaN for
    fewer than two values, which no test of BEYOND_SE passes)."""
    d = np.asarray(d, float)
    se = d.std(ddof=1) / np.sqrt(len(d)) if len(d) > 1 else float("nan")
    return float(d.mean()) if len(d) else float("nan"), float(se)


def run_grids(out: Path, seeds, conditions: dict, names, overrides=(), estimators=()) -> None:
    """`auvsim stress --grid navigation` on 2 workers for every seed and every condition in `names`
    (conditions: name -> (its overrides, ...)), with the common `overrides` and each --estimator,
    into OUT/sSEED/NAME/; SystemExit naming the seed and condition of a grid that fails."""
    from auvsim.cli import main as auvsim

    for s in seeds:
        for c in names:
            args = ["stress", "--grid", "navigation", "--out", str(out / f"s{s}" / c), "--workers", "2", "-q"]
            for o in [*overrides, f"seed={s}", *conditions[c][0]]:
                args += ["--set", o]
            for e in estimators:
                args += ["--estimator", str(e)]
            if auvsim(args) != 0:
                raise SystemExit(f"the grid of seed {s}, condition {c} failed")


def results(out: Path, condition: str) -> list[tuple[str, dict]]:
    """(seed folder name, results.json contents) of every seed's run of one condition, by seed."""
    return [(p.parent.parent.name, json.loads(p.read_text())) for p in sorted(out.glob(f"s*/{condition}/results.json"))]


def main(argv, doc: str, conditions: dict, run, report, flag: str = "conditions", estimators: bool = True) -> int:
    """The experiments' command line: `run --out OUT [--seeds ...] [--FLAG ...] [--estimator ...]`
    calls run(out, seeds, names[, estimators]); `report --out OUT [--write PATH]` prints
    report(out, write) and writes it to PATH."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--out", required=True, type=Path)
    r.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    if estimators:
        r.add_argument("--estimator", action="append", default=[])
    r.add_argument(f"--{flag}", nargs="+", choices=list(conditions), default=list(conditions))
    p = sub.add_parser("report")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--write", type=Path)
    args = ap.parse_args(argv)
    if args.cmd == "run":
        extra = [args.estimator] if estimators else []
        run(args.out, args.seeds, getattr(args, flag), *extra)
        return 0
    text = report(args.out, args.write)
    if args.write:
        args.write.parent.mkdir(parents=True, exist_ok=True)
        args.write.write_text(text)
    print(text)
    return 0
