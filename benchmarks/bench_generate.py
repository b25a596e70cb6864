"""Generation benchmark (not a test): end-to-end dataset generation vs raw mj_step.

    python benchmarks/bench_generate.py [--preset paper] [--batch 20] [--duration 100] [--batches 3]
        [--workers 1] [--writer fork] [--cpu 0] [--set dataset.compression=lzf ...] [--scaling]

Prints, measured in this run: the end-to-end generation rate (simulated
vehicle-seconds per wall second: dynamics, autopilots, guidance, waves,
sensors, ground truth, HDF5 writing) over `--batches` batches of `--batch`
vehicles, the raw mj_step rate of the same batched MuJoCo model with the
forcing off (best of three, same units, same integrator; measured before and after the
generation, the faster kept, and `raw_drift` the rate before over after less one: far from 0, the
machine's speed changed during the run), their ratio, the ratio per core
(`ratio_per_core`: end to end over the sum of raw mj_step measured on each core the run keeps busy:
one per worker, plus the writer's where a thread or forked child writes beside the simulation), the
HDF5 bytes per trajectory (scaled to the preset's duration) and the peak
resident memory of the process and its workers. `--scaling` also runs two
workers and prints their rate against twice one worker's. The last line is one
JSON object with these numbers.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import resource
import tempfile
import time
from pathlib import Path

import mujoco

from auvsim.data import generate as datagen
from auvsim.data.config import apply_override, build_config, load_preset, validate_config
from auvsim.dynamics.world import World
from auvsim.environment.seabed import Seabed


def peak_rss_mb() -> float:
    """Peak resident set size of this process and of its finished children [MB] (Linux: ru_maxrss in kB)."""
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return max(own, kids) / 1024.0


@contextlib.contextmanager
def pinned(cpu: int | None):
    """Run the block (and processes started in it) on one CPU (Linux sched_setaffinity); None: as is.
    Cores of a virtual machine can differ in speed: compare rates measured on the same one."""
    if cpu is None or not hasattr(os, "sched_setaffinity"):
        yield
        return
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {cpu})
    try:
        yield
    finally:
        os.sched_setaffinity(0, before)


def end_to_end(cfg: dict, workers: int, writer: str | None = "inline") -> tuple[float, dict]:
    """(simulated vehicle-s per wall s, summary); writer as generate()'s (default inline: one thread)."""
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        summary = datagen.generate(cfg, Path(d) / "bench.h5", workers=workers, progress=False, writer=writer)
        wall = time.perf_counter() - t0
    ds = cfg["dataset"]
    return ds["trajectories"] * ds["duration_s"] / wall, summary


def raw_mj_step(cfg: dict, n_vehicles: int, steps: int = 2000, repeats: int = 3) -> float:
    ds = cfg["dataset"]
    w = World(ds["vehicle"], n=n_vehicles, dt=ds["dt_s"], seabed=Seabed(build_config(cfg).seabed), hydro=False)
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(w.model, w.data)
        best = max(best, steps * ds["dt_s"] * n_vehicles / (time.perf_counter() - t0))
    return best


def cores_used(workers: int, writer: str, cpu: int | None) -> list[int]:
    """The CPUs a run keeps busy: one per worker, plus one where a single worker's writer (thread or
    fork) works beside the simulation; at most those this process may use."""
    if cpu is not None:
        return [cpu]
    allowed = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else list(range(os.cpu_count() or 1))
    n = workers + (1 if workers == 1 and writer in ("thread", "fork") else 0)
    return allowed[: max(1, min(n, len(allowed)))]


def raw_on(cfg: dict, n_vehicles: int, cpu: int) -> float:
    """raw_mj_step on one CPU (cores of a virtual machine can differ in speed)."""
    with pinned(cpu):
        return raw_mj_step(cfg, n_vehicles)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--batch", type=int, default=20, help="vehicles per batch")
    ap.add_argument("--duration", type=float, default=100.0, help="simulated seconds per trajectory")
    ap.add_argument("--batches", type=int, default=3, help="batches per run (writing overlaps the next batch)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--scaling", action="store_true", help="also run 2 workers against 1 (2x the batches)")
    ap.add_argument(
        "--writer",
        choices=(*datagen.WRITERS, "auto"),
        default="auto",
        help="one worker: write after each batch, or in a forked child or a thread while the next batch is "
        "simulated (auto, the default: generate's default, as generate.py runs; inline with --cpu)",
    )
    ap.add_argument("--cpu", type=int, help="one worker, in line: run on this CPU only (and raw mj_step too)")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="configuration override, e.g. dataset.compression=lzf",
    )
    args = ap.parse_args(argv)
    raw = load_preset(args.preset)
    for a in args.set:
        apply_override(raw, a)
    full_duration = raw["dataset"]["duration_s"]
    raw["dataset"].update(trajectories=args.batch * args.batches, batch_size=args.batch, duration_s=args.duration)
    raw.setdefault("dvl", {})["outages"] = [
        o for o in raw.get("dvl", {}).get("outages", []) if o["end_s"] <= args.duration
    ]
    cfg = validate_config(raw)
    end_to_end(dict(cfg, dataset=dict(cfg["dataset"], trajectories=1, batch_size=1, duration_s=2.0)), 1)  # warm-up
    writer = None if args.writer == "auto" else args.writer
    if args.cpu is not None and args.writer == "auto":
        writer = "inline"
    if args.cpu is not None and (args.workers > 1 or writer != "inline"):
        ap.error("--cpu pins one thread of work: use it with --workers 1 --writer inline")
    with pinned(args.cpu):
        raw_before = raw_mj_step(cfg, args.batch)
        gen_rate, summary = end_to_end(cfg, args.workers, writer)
        raw_after = raw_mj_step(cfg, args.batch)
    raw_rate = max(raw_before, raw_after)  # the faster: a ratio that errs low
    used = cores_used(args.workers, writer or datagen.default_writer(args.batches), args.cpu)
    raw_per_core = {c: raw_rate if args.cpu is not None else raw_on(cfg, args.batch, c) for c in used}
    ratio_per_core = gen_rate / sum(raw_per_core.values())
    ds = cfg["dataset"]
    per_traj = summary["bytes_per_trajectory"] * full_duration / args.duration
    print(
        f"preset {args.preset}, vehicle {ds['vehicle']}, {args.batches} batches of {args.batch} vehicles, "
        f"{args.duration:g} s each, dt {ds['dt_s']} s, {args.workers} worker(s), compression "
        f"{ds['compression']}{'' if ds['compression'] != 'gzip' else ' ' + str(ds['compression_level'])}, "
        f"float32 {ds['float32']}, truth {ds['truth_rate_hz']:g} Hz"
    )
    print(f"end-to-end generation: {gen_rate:10,.0f} simulated vehicle-s per wall s (incl. HDF5 writing)")
    print(
        f"raw mj_step, same model: {raw_rate:10,.0f} simulated vehicle-s per wall s (forcing off, one process; "
        f"the faster of {raw_before:,.0f} before and {raw_after:,.0f} after the generation)"
    )
    print(f"ratio generation / raw:  {gen_rate / raw_rate / args.workers:10.3f} (per worker)")
    print(
        f"ratio per core:          {ratio_per_core:10.3f} (over the sum of raw mj_step on the {len(used)} core(s) "
        f"the run uses: {', '.join(f'cpu {c} {r:,.0f}' for c, r in raw_per_core.items())})"
    )
    print(f"HDF5 per trajectory:     {per_traj / 1e6:10.2f} MB for {full_duration:g} s")
    result = {
        "preset": args.preset,
        "batch": args.batch,
        "batches": args.batches,
        "duration_s": args.duration,
        "workers": args.workers,
        "writer": writer or datagen.default_writer(args.batches),
        "cpu": args.cpu,
        "compression": ds["compression"],
        "float32": ds["float32"],
        "end_to_end_vehicle_s_per_s": round(gen_rate, 1),
        "raw_mj_step_vehicle_s_per_s": round(raw_rate, 1),
        "raw_drift": round(raw_before / raw_after - 1, 4),
        "ratio": round(gen_rate / raw_rate / args.workers, 4),
        "cores": len(used),
        "raw_mj_step_per_core": {str(c): round(r, 1) for c, r in raw_per_core.items()},
        "ratio_per_core": round(ratio_per_core, 4),
        "bytes_per_trajectory": int(per_traj),
    }
    if args.scaling:
        two = dict(cfg, dataset=dict(ds, trajectories=2 * ds["trajectories"]))
        rate2, _ = end_to_end(two, 2)
        rate1, _ = end_to_end(cfg, 1)
        pair = cores_used(2, "inline", None)
        raw_pair = sum(raw_per_core.get(c) or raw_on(cfg, args.batch, c) for c in pair)
        print(f"two workers per core:    {rate2 / raw_pair:10.3f} (over raw mj_step on cpus {pair})")
        print(
            f"two workers: {rate2:,.0f} vs one worker {rate1:,.0f} vehicle-s/s: {rate2 / (2 * rate1):.3f} "
            "of twice one worker"
        )
        result.update(
            one_worker_vehicle_s_per_s=round(rate1, 1),
            two_workers_vehicle_s_per_s=round(rate2, 1),
            two_worker_efficiency=round(rate2 / (2 * rate1), 3),
            two_workers_ratio_per_core=round(rate2 / raw_pair, 4),
        )
    result["peak_rss_mb"] = round(peak_rss_mb(), 1)
    print(f"peak resident memory:    {result['peak_rss_mb']:10.0f} MB (this process and its workers)")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
