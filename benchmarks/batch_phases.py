"""Where one process's generation time goes, without a profiler (not a test).

    python benchmarks/batch_phases.py [--preset paper] [--batch 20] [--duration 100] [--batches 3] [--cpu 0]
        [--repeats 1] [--write PATH]

Generates `--batches` batches in line (one process, no writer beside it), pinned to `--cpu`, after a
short warm-up run, with a wall-clock timer around each of the three phases of a batch: simulating
it (data.batches.run_batch: World.advance with the controller between its calls; the compiled
stepping's own share, stepper.Advancer, also on its own), finishing it
(RanBatch.finish: the DVL's pings, the IMU's and depth sensor's noise, the truth's derived fields)
and storing it (store.write_trajectory: compression, checksums and HDF5), the compiled stepping
also per batch, and after the generation the first batch's World stepped alone (no controller or
sensor between its runs) for comparison. Raw `mj_step` of the same
batched model with the forcing off (best of three, the same core) gives the floor. Prints each
phase in µs per step of the batch, its share of the wall time and the ratio bound it sets (raw
`mj_step` over that phase alone: what the end-to-end ratio could reach if everything else were
free), then a JSON line; `--repeats R --write docs/generation_phases.md` also writes R repeats'
table. Raw `mj_step` is measured before and after the generation, the faster
kept: a virtual machine's speed drifts between runs (end to end here 143–169 µs per step of 20
vehicles in runs minutes apart), so compare phases within one run.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import sys
import tempfile
import time
import weakref
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_generate import pinned, raw_mj_step  # noqa: E402
from report_generation import config  # noqa: E402

from auvsim.data import batches, store  # noqa: E402
from auvsim.data import generate as datagen  # noqa: E402
from auvsim.data.config import build_config  # noqa: E402
from auvsim.dynamics import stepper  # noqa: E402
from auvsim.dynamics.truth import TruthRecorder  # noqa: E402
from auvsim.sensors.common import NO_TAP  # noqa: E402

#: (module or class, function, phase name); "advance" runs inside "simulate"
PHASES = [
    (batches, "run_batch", "simulate"),
    (stepper.Advancer, "__call__", "advance"),
    (batches.RanBatch, "finish", "finish"),
    (store, "write_trajectory", "store"),
]
NESTED = ("advance",)


def timed(totals: dict, by_batch: list):
    """Wrap each phase's function so that its wall time adds to totals[phase], the compiled
    stepping's also to by_batch's last entry, a new one for each new Advancer (one per batch; known
    by a weak reference, not by id, which a freed Advancer's successor may take); returns an undo."""
    last = [lambda: None]
    saved = []
    for owner, name, phase in PHASES:
        f = getattr(owner, name)

        @functools.wraps(f)
        def g(*a, _f=f, _phase=phase, **k):
            t0 = time.perf_counter()
            try:
                return _f(*a, **k)
            finally:
                dt = time.perf_counter() - t0
                totals[_phase] = totals.get(_phase, 0.0) + dt
                if _phase == "advance":
                    if a[0] is not last[0]():
                        last[0] = weakref.ref(a[0])
                        by_batch.append(0.0)
                    by_batch[-1] += dt

        saved.append((owner, name, f))
        setattr(owner, name, g)
    return lambda: [setattr(o, n, f) for o, n, f in saved]


ORDER = ("simulate", *NESTED, "finish", "store", "other")


def measure(preset: str, batch: int, batches: int, duration: float, cpu: int) -> dict:
    """One run: µs per step of the batch of raw mj_step, end to end and each phase (ORDER)."""
    cfg = config(preset, batch, batches, duration)
    steps = batches * round(duration / cfg["dataset"]["dt_s"])
    totals: dict = {}
    with pinned(cpu), tempfile.TemporaryDirectory() as d:  # pinned: a no-op where affinity is not settable
        datagen.generate(config(preset, batch, 1, 20.0), Path(d) / "w.h5", progress=False, writer="inline")
        raw_before = raw_mj_step(cfg, batch)  # vehicle-s per wall s
        by_batch: list = []
        undo = timed(totals, by_batch)
        try:
            t0 = time.perf_counter()
            datagen.generate(cfg, Path(d) / "p.h5", progress=False, writer="inline")
            wall = time.perf_counter() - t0
        finally:
            undo()
        alone = advance_alone_s(cfg, steps // batches)
        raw_after = raw_mj_step(cfg, batch)
        raw_rate = max(raw_before, raw_after)
    us = {k: v / steps * 1e6 for k, v in totals.items()}
    us["other"] = wall / steps * 1e6 - sum(v for k, v in us.items() if k not in NESTED)
    per_batch = [v / (steps // batches) * 1e6 for v in by_batch]
    return {
        "raw": batch * cfg["dataset"]["dt_s"] / raw_rate * 1e6,
        "raw_drift": raw_before / raw_after - 1,  # > 0: the machine was faster before the generation
        "end_to_end": wall / steps * 1e6,
        **us,
        "advance_alone": alone / (steps // batches) * 1e6,
        "advance_by_batch": per_batch,
    }


def advance_alone_s(cfg: dict, steps: int) -> float:
    """Wall seconds of the compiled stepping alone, the best of three: the first batch's World
    (data.batches.batch_world: its vehicles, currents, waves, seabed) at 1.5 m/s, its truth
    recorded every step, in runs of the controller's length with no controller or sensor between
    them: what World.advance costs inside generation if nothing around it slowed it."""
    c = build_config(cfg)
    specs = batches.plan(c)[: c.dataset.batch_size]
    every = c.dataset.control_every
    best = np.inf
    for _ in range(3):
        world = batches.batch_world(c, specs)
        world.data.qvel[0::6] = 1.5
        world.data.act[2::3] = world.data.ctrl[2::3] = 600.0  # propeller [rpm]
        rec = TruthRecorder(steps + 1, world.n, 9.81)
        rows, taps = np.arange(steps + 1, dtype=np.int64), np.full((1, steps + 1), -1, np.int64)
        with world.stepping():
            advance = world.advancer(rows, rec.rows(), taps, (NO_TAP,))
            t0 = time.perf_counter()
            for j in range(0, steps, every):
                advance(j, min(j + every, steps))
            best = min(best, time.perf_counter() - t0)
    return best


def report(runs: list, args, command: str) -> str:
    """Markdown: every repeat's phases in µs per step and the ratio bound each sets alone."""
    cols = ("raw", "end_to_end", *ORDER, "advance_alone")
    lines = [
        "# Where generation's time goes, one process on one core\n",
        f"Written by `{command}` ({platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}); every number below is from that one run. {args.batches} batches of "
        f"{args.batch} vehicles x {args.duration:g} s (`{args.preset}` preset) generated in line (no writer "
        f"beside the simulation) on CPU {args.cpu}, {len(runs)} repeats, each with raw `mj_step` of the same "
        "batched model (forcing off) measured before and after it, the faster kept (`raw drift`: the rate before "
        "over the rate after, less one; far from 0, the machine's speed changed during the repeat and its ratio "
        "mixes two speeds). Phases, timed by a wall clock "
        "around each call (benchmarks/batch_phases.py): `simulate` (data.batches.run_batch: World.advance and the "
        "controller between its calls), `advance` (the compiled stepping inside it, stepper.Advancer), `finish` "
        "(RanBatch.finish: DVL pings, IMU and depth noise, the truth's derived fields), `store` "
        "(store.write_trajectory: compression, checksums, HDF5), `other` (the rest); `advance_alone`: the "
        "compiled stepping of the first batch's World (data.batches.batch_world) in runs of the controller's "
        "length with nothing between them, after the generation (best of three). µs per step of the batch:\n",
        "| repeat | " + " | ".join(cols) + " | raw drift | ratio |",
        "| --- |" + " --- |" * (len(cols) + 2),
    ]
    for i, r in enumerate(runs, 1):
        lines.append(
            f"| {i} | "
            + " | ".join(f"{r[c]:.1f}" for c in cols)
            + f" | {100 * r['raw_drift']:+.0f} % | {r['raw'] / r['end_to_end']:.3f} |"
        )
    lines += [
        "",
        "The compiled stepping inside generation, batch by batch (µs per step; the first batch of each repeat "
        "first), against `advance_alone`:",
        "",
        "| repeat | "
        + " | ".join(f"batch {b + 1}" for b in range(len(runs[0]["advance_by_batch"])))
        + " | advance_alone |",
        "| --- |" + " --- |" * (len(runs[0]["advance_by_batch"]) + 1),
    ]
    for i, r in enumerate(runs, 1):
        lines.append(
            f"| {i} | " + " | ".join(f"{v:.1f}" for v in r["advance_by_batch"]) + f" | {r['advance_alone']:.1f} |"
        )
    lines += [
        "",
        "The ratio each phase would allow if everything else took no time (raw `mj_step` over the phase; "
        "range over the repeats):",
        "",
        "| phase | ratio bound |",
        "| --- | --- |",
    ]
    for c in ORDER[:-1]:
        b = [r["raw"] / r[c] for r in runs]
        lines.append(f"| {c} | {min(b):.2f}–{max(b):.2f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--batch", type=int, default=20)
    ap.add_argument("--duration", type=float, default=100.0)
    ap.add_argument("--batches", type=int, default=3)
    ap.add_argument("--cpu", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--write", type=Path, help="also write the markdown report there")
    args = ap.parse_args(argv)
    runs = []
    for _ in range(args.repeats):
        r = measure(args.preset, args.batch, args.batches, args.duration, args.cpu)
        runs.append(r)
        print(
            f"{args.batches} batches of {args.batch} x {args.duration:g} s ({args.preset}), in line on CPU {args.cpu}: "
            f"{r['end_to_end']:.1f} µs per step, raw mj_step {r['raw']:.1f} µs (ratio {r['raw'] / r['end_to_end']:.3f})"
        )
        print(
            "  the compiled stepping by batch "
            + ", ".join(f"{v:.1f}" for v in r["advance_by_batch"])
            + f" µs per step; alone {r['advance_alone']:.1f}"
        )
        for k in ORDER:
            name = f"  of it {k}" if k in NESTED else k
            bound = f"{r['raw'] / r[k]:.2f}" if r[k] > 0 else "-"
            print(
                f"  {name:16s} {r[k]:7.1f} µs per step  {r[k] / r['end_to_end'] * 100:5.1f} %  "
                f"ratio bound if the rest were free {bound}"
            )
    if args.write:
        command = "python benchmarks/batch_phases.py " + " ".join(argv if argv is not None else sys.argv[1:])
        args.write.write_text(report(runs, args, command.strip()))
    last = {
        k if k == "raw_drift" else f"{k}_us_per_step": [round(x, 2) for x in v] if isinstance(v, list) else round(v, 3)
        for k, v in runs[-1].items()
    }
    print(json.dumps({"preset": args.preset, "batch": args.batch, "cpu": args.cpu, "repeats": len(runs), **last}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
