"""Generation speed of this checkout against another, measured in one run (not a test).

    python benchmarks/compare_revisions.py --base ../auvsim-4bcc74b [--repeats 3] [--write docs/x.md]

Runs benchmarks/bench_generate.py of each checkout in turn (base, this one, base, ...) on the
same machine, for each configuration of CONFIGS, `--repeats` times, and prints per configuration
the best rate of each and their ratio (this / base): end-to-end generation in simulated vehicle-s
per wall s, and each run's raw mj_step beside it so that a slow phase of the host shows. The base
is any other checkout of the project (e.g. `git worktree add ../auvsim-base 4bcc74b`) with the
same Python environment. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent

#: label -> bench_generate.py arguments: one worker with its default writer at 20 and 64 vehicles
#: per batch, and two workers against one
CONFIGS = {
    "20 vehicles x 100 s, 3 batches": ["--batch", "20", "--duration", "100", "--batches", "3"],
    "64 vehicles x 50 s, 3 batches": ["--batch", "64", "--duration", "50", "--batches", "3"],
    "two workers, 20 x 100 s, 2 x 3 batches": ["--batch", "20", "--duration", "100", "--batches", "3", "--scaling"],
}


def bench(checkout: Path, args: list[str]) -> dict:
    """bench_generate.py's JSON last line, run in `checkout` (its own package imported)."""
    out = subprocess.run(
        [sys.executable, "benchmarks/bench_generate.py", *args],
        cwd=checkout,
        env=dict(os.environ, PYTHONPATH=str(checkout)),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def rate(result: dict, scaling: bool) -> float:
    return result["two_workers_vehicle_s_per_s"] if scaling else result["end_to_end_vehicle_s_per_s"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="the other checkout (a folder with benchmarks/bench_generate.py)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each checkout per configuration")
    ap.add_argument("--write", help="markdown file to write the table to")
    args = ap.parse_args(argv)
    base = Path(args.base).resolve()
    if not (base / "benchmarks" / "bench_generate.py").is_file():
        print(f"compare_revisions: error: {base} has no benchmarks/bench_generate.py", file=sys.stderr)
        return 2
    rev, dirty = {}, {}
    for name, where in (("base", base), ("this", HERE)):
        git = {"cwd": where, "capture_output": True, "text": True}
        rev[name] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], **git).stdout.strip()
        dirty[name] = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], **git).stdout)
    rows = {}
    for label, cfg_args in CONFIGS.items():
        scaling = "--scaling" in cfg_args
        runs = {"base": [], "this": []}
        for _ in range(args.repeats):
            for name, where in (("base", base), ("this", HERE)):
                r = bench(where, cfg_args)
                runs[name].append((rate(r, scaling), r["raw_mj_step_vehicle_s_per_s"]))
                print(f"{label}: {name} {runs[name][-1][0]:,.0f} (raw mj_step {runs[name][-1][1]:,.0f})", flush=True)
        best = {k: max(v)[0] for k, v in runs.items()}
        rows[label] = {"runs": runs, "best": best, "ratio": best["this"] / best["base"]}
    lines = [
        "# Generation speed against another revision\n",
        f"Written by `python benchmarks/compare_revisions.py --base CHECKOUT --repeats {args.repeats}"
        f"{' --write ' + args.write if args.write else ''}` on {platform.machine()}, "
        f"{len(os.sched_getaffinity(0))} cores, Python {platform.python_version()}: this checkout "
        f"({rev['this'] or '?'}{', with uncommitted changes' if dirty['this'] else ''}) against "
        f"{rev['base'] or '?'}{' (with uncommitted changes)' if dirty['base'] else ''}, each "
        "configuration run by the two in turn. Rates are simulated vehicle-seconds per wall second "
        "(benchmarks/bench_generate.py, the default writer; for two workers their combined rate); raw "
        "`mj_step` of the same model measured in each run, in brackets.\n",
        f"| configuration | {rev['base']} (runs) | {rev['this']} (runs) | best / best |",
        "| --- | --- | --- | --- |",
    ]
    for label, row in rows.items():
        cells = [
            f"**{row['best'][k]:,.0f}** (" + ", ".join(f"{r:,.0f} [{m:,.0f}]" for r, m in row["runs"][k]) + ")"
            for k in ("base", "this")
        ]
        lines.append(f"| {label} | {cells[0]} | {cells[1]} | **{row['ratio']:.3f}** |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        Path(args.write).write_text(text)
    print(json.dumps({"base": rev["base"], "this": rev["this"], **{k: round(v["ratio"], 4) for k, v in rows.items()}}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
