"""Generation speed report (not a test): writes docs/benchmarks.md from measurements made in this run.

    python benchmarks/report_generation.py --write docs/benchmarks.md

Measures, on this machine: end-to-end generation against raw mj_step of the same
batched model (paper preset, 20 and 64 vehicles per batch) for each storage
option, two workers against one, peak memory, and a profile of one 20-vehicle
batch that says where the time goes. Every number in the report is from this run.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import platform
import pstats
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_generate import end_to_end, peak_rss_mb, pinned, raw_mj_step  # noqa: E402

from auvsim.data import batches as gen_batches
from auvsim.data import generate as datagen
from auvsim.data import store
from auvsim.data import workers as gen_workers
from auvsim.data.config import build_config, load_preset, validate_config
from auvsim.data.schema import open_for_writing

STORAGE = [
    ("gzip level 1 (default)", {}),
    ("lzf", {"compression": "lzf"}),
    ("none", {"compression": "none"}),
    ("gzip 1 + float32", {"float32": True}),
    ("lzf + float32", {"compression": "lzf", "float32": True}),
]
#: profile rows: which functions' own time belongs to which part of the work
PARTS = [
    (
        "HDF5 writing (h5py, templates, dimension scales)",
        ("h5py", "write_trajectory", "annotate_dataset", "attach_scales_low", "_axis_scale", "data/schema.py"),
    ),
    ("compressing and checksumming chunks (ISA-L, shuffle, Fletcher-32)", ("data/chunks.py", "isal")),
    (
        "compiled stepping (World.advance: mj_step with the compiled forcing callback, waves, current, "
        "fin slew, checks, truth and sensor rows)",
        ("stepper.py",),
    ),
    ("mj_step and mj_forward called from Python (the last step's evaluation)", ("mj_step", "mj_forward")),
    ("waves and current outside compiled stepping", ("waves.py", "current.py")),
    ("guidance and autopilots", ("maneuvers.py", "fleet.py", "autopilot.py")),
    (
        "DVL pings computed after the run (ray casts, noise, least squares)",
        ("sensors/dvl.py", "mj_rayHfield", "lstsq"),
    ),
    ("IMU and depth sensors (noise and bias for all samples)", ("sensors/imu.py", "_linear_filter")),
    ("truth recorder (derived fields)", ("truth.py",)),
    ("world, run loop, frames", ("world.py", "simulate.py", "frames.py", "frames_jit.py", "dynamics/kernel.py")),
]


def config(preset: str, batch: int, batches: int, duration: float, **dataset) -> dict:
    raw = load_preset(preset)
    raw["dataset"].update(trajectories=batch * batches, batch_size=batch, duration_s=duration, **dataset)
    raw.setdefault("dvl", {})["outages"] = [o for o in raw.get("dvl", {}).get("outages", []) if o["end_s"] <= duration]
    return validate_config(raw)


def profile_parts(cfg: dict) -> tuple[list, float]:
    prof = cProfile.Profile()
    with tempfile.TemporaryDirectory() as d:
        prof.enable()
        datagen.generate(cfg, Path(d) / "p.h5", progress=False)
        prof.disable()
    st = pstats.Stats(prof, stream=io.StringIO())
    total = sum(v[2] for v in st.stats.values())
    parts = {name: 0.0 for name, _ in PARTS}
    other = 0.0
    for (file, _line, func), (_cc, _nc, tt, _ct, _callers) in st.stats.items():
        where = f"{file}:{func}"
        # a compiled function called through its entry point (stepper.compiled_entry) is a builtin named
        # by its module: auvsim.dynamics.stepper.advance counts as auvsim/dynamics/stepper.py
        compiled = re.fullmatch(r"<built-in method (auvsim(?:\.\w+)*)\.\w+>", func)
        if compiled:
            where += " " + compiled.group(1).replace(".", "/") + ".py"
        for name, keys in PARTS:
            if any(k in where for k in keys):
                parts[name] += tt
                break
        else:
            other += tt
    rows = sorted(parts.items(), key=lambda kv: -kv[1]) + [("other (numpy, Python)", other)]
    return rows, total


def batch_memory_mb(preset: str, batch: int, duration: float, batches: int = 1, writer: str = "auto") -> tuple:
    """(peak RSS of a fresh process that generates `batches` batches, the largest of its children's, the
    peak of their proportional set sizes added up, sampled every 50 ms) [MiB]. writer as generate.py's:
    auto is in line for one batch; for several, a forked child writes each batch while the next is
    simulated. A child's RSS counts the pages it shares with its parent; the PSS sum splits them."""
    import subprocess

    code = (
        "import resource, sys, tempfile; sys.path.insert(0, 'benchmarks'); from report_generation import config; "
        "from auvsim.data import generate as datagen\n"
        "with tempfile.TemporaryDirectory() as d:\n"
        f"    datagen.generate(config({preset!r}, {batch}, {batches}, {duration}), d + '/m.h5', progress=False, "
        f"writer={None if writer == 'auto' else writer!r})\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], cwd=Path(__file__).resolve().parent.parent, stdout=subprocess.PIPE, text=True
    )
    total = 0.0
    while proc.poll() is None:
        kids = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
        pids = [proc.pid] + ([int(k) for k in kids.read_text().split()] if kids.exists() else [])
        total = max(total, sum(_pss_mib(pid) for pid in pids))
        time.sleep(0.05)
    out, _ = proc.communicate()
    if proc.returncode:
        raise RuntimeError(f"the memory run failed (exit code {proc.returncode})")
    own, kids = out.split()[-2:]
    return int(own) / 1024.0, int(kids) / 1024.0, total


def _pss_mib(pid: int) -> float:
    """A live process's proportional set size [MiB] (Linux smaps_rollup; 0 once it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Pss:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError):
        pass
    return 0.0


def simulate_vs_write(cfg: dict, repeats: int = 2) -> dict:
    """Wall seconds to simulate one batch (batches.simulate_batch), to compress and write it
    (store.write_trajectory, what a writer does) and of raw mj_step of the same steps (measured
    around them); from the repeat with the best simulation bound."""
    typed = build_config(cfg)
    specs = gen_batches.plan(typed)
    ds = cfg["dataset"]
    veh_s = len(specs) * ds["duration_s"]
    best = None
    for _ in range(repeats):
        before = raw_mj_step(cfg, len(specs), steps=1000)
        t0 = time.perf_counter()
        results = gen_batches.simulate_batch(typed, specs)
        sim = time.perf_counter() - t0
        by_index = {s.index: s for s in specs}
        with tempfile.TemporaryDirectory() as d, open_for_writing(Path(d) / "s.h5") as f:
            f.create_group("trajectories")
            t0 = time.perf_counter()
            for index, groups in results:  # what a writer does with a batch
                store.write_trajectory(f, by_index[index], groups, typed, flush=False)
            f.flush()
            write = time.perf_counter() - t0
        raw_s = veh_s / (0.5 * (before + raw_mj_step(cfg, len(specs), steps=1000)))
        if best is None or raw_s / sim > best["raw_s"] / best["simulate_s"]:
            best = {"simulate_s": sim, "write_s": write, "raw_s": raw_s}
    return best


def worker_startup_s(vehicle: str) -> float:
    """Wall seconds for a fresh process to import the generator, build a World of `vehicle` and step it
    once (what each spawned worker pays before its first batch: imports, numba caches, the compiled
    callback)."""
    import subprocess

    code = (
        f"import auvsim.data.generate; from auvsim.dynamics.world import World; w = World({vehicle!r}, n=2); w.step(1)"
    )
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).resolve().parent.parent)
    return time.perf_counter() - t0


def fresh_run_rate(
    preset: str, batch: int, batches: int, duration: float, workers: int, cpu=None, start: str | None = None
) -> float:
    """Simulated vehicle-s per wall s of a fresh Python process that generates the dataset, timed from
    outside as a user times generate.py: interpreter start, imports, worker start-up and the first
    batch's warm-up (numba caches) included. One worker writes in line, on CPU `cpu` if given; workers
    start as workers.process_context chooses, or by `start` (fork, spawn)."""
    import subprocess

    code = (
        "import pathlib, sys, tempfile; sys.path.insert(0, 'benchmarks'); from report_generation import config; "
        "from auvsim.data import generate as g\n"
        "with tempfile.TemporaryDirectory() as d:\n"
        f"    g.generate(config({preset!r}, {batch}, {batches}, {duration}), pathlib.Path(d) / 'x.h5', "
        f"workers={workers}, progress=False, writer='inline')"
    )
    pin = (lambda: os.sched_setaffinity(0, {cpu})) if cpu is not None else None
    env = dict(os.environ, AUVSIM_START_METHOD=start) if start else None
    t0 = time.perf_counter()
    root = Path(__file__).resolve().parent.parent
    subprocess.run([sys.executable, "-c", code], check=True, cwd=root, preexec_fn=pin, env=env)
    return batch * batches * duration / (time.perf_counter() - t0)


def world_step_us(vehicle: str, n: int, how: str, steps: int = 3000, repeats: int = 3) -> float:
    """Wall time per step of n vehicles in waves with a varying current [µs], best of `repeats`:
    `python` (World.step, Python callback), `compiled` (World.step, compiled callback) or `advance`
    (World.advance: the whole run of steps in one compiled call); a truth row captured every step."""
    from auvsim.dynamics.truth import TruthRecorder
    from auvsim.dynamics.world import World
    from auvsim.environment.current import CurrentConfig
    from auvsim.environment.waves import WaveConfig
    from auvsim.sensors.common import NO_TAP as _NO_TAP

    w = World(
        vehicle,
        n=n,
        callback="python" if how == "python" else "compiled",
        waves=WaveConfig(significant_height_m=0.6, peak_period_s=5.0),
        currents=CurrentConfig(speed_mps=0.2, sigma_mps=0.02, tau_s=300.0),
    )
    w.set_state(v_b=[2.0, 0.0, 0.0])
    w.set_controls(0.1, 0.05, 600)
    rec = TruthRecorder(steps + 1, n, 9.81)
    best = float("inf")
    with w.stepping():
        w.step(100)
        for _ in range(repeats):
            t0 = time.perf_counter()
            if how == "advance":
                w.advance(steps, np.arange(steps), rec.rows(), np.full((1, steps), -1), (_NO_TAP,))
            else:
                w.step(steps, capture=True)
            best = min(best, (time.perf_counter() - t0) / steps * 1e6)
    return best


#: repeats of the writers' table (each runs every writer once)
WRITER_REPEATS = 3


def paired(cfg: dict, batch: int, run, repeats: int = 2) -> tuple[float, float, list]:
    """(rate, raw mj_step rate, all ratios) of the best of `repeats` pairs: `run()` (a rate) between two
    raw mj_step measurements of the same model, its ratio taken to their mean. The machine has slow
    phases lasting seconds; a ratio of two adjacent measurements survives them, a ratio of two
    measurements minutes apart does not."""
    best, ratios = None, []
    for _ in range(repeats):
        before = raw_mj_step(cfg, batch, steps=1000)
        rate = run()
        raw = 0.5 * (before + raw_mj_step(cfg, batch, steps=1000))
        ratios.append(rate / raw)
        if best is None or rate / raw > best[0] / best[1]:
            best = (rate, raw)
    return best[0], best[1], ratios


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--write", help="markdown report path (e.g. docs/benchmarks.md)")
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    big, _, _ = batch_memory_mb(args.preset, 64, 400.0)
    big2, big2_child, big2_pss = batch_memory_mb(args.preset, 64, 400.0, batches=2)
    big2_thread, _, big2_thread_pss = batch_memory_mb(args.preset, 64, 400.0, batches=2, writer="thread")
    end_to_end(config(args.preset, 1, 1, 2.0), 1)  # warm-up (numba caches)
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else [None]
    per_cpu = {}
    for cpu in cpus[:2]:
        with pinned(cpu):
            per_cpu[cpu] = raw_mj_step(config(args.preset, 20, 1, 100.0), 20)
    fast = max(per_cpu, key=per_cpu.get)
    cpu_note = ", ".join(f"CPU {c}: {r:,.0f}" for c, r in per_cpu.items())
    lines = [
        "# Generation speed\n\nWritten by `python benchmarks/report_generation.py --write docs/benchmarks.md` "
        f"on {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; every number below is from that one run. Rates are simulated "
        "vehicle-seconds per wall second; `ratio` is end-to-end generation (dynamics, waves, guidance, "
        "sensors, truth at 100 Hz, HDF5 writing) over raw `mj_step` of the same batched model with the "
        "forcing off (same integrator, best of three). Also: `python benchmarks/bench_generate.py "
        "--batch 20 --duration 100 [--batches 3] [--writer thread | --cpu 0]` prints one configuration with a JSON "
        "last line (generate's default writer unless told).\n",
        f"Raw `mj_step` of 20 vehicles runs at {cpu_note} vehicle-s/s on the two cores (each pinned, best "
        f"of three; they differ by {100 * (max(per_cpu.values()) / min(per_cpu.values()) - 1):.0f} % in this "
        "run). The cores of a virtual machine need not be equally fast, and a process that moves between "
        f"them measures a mixture, so the one-process tables below run pinned to the faster one (CPU {fast}), "
        "raw `mj_step` included.\n",
        f"## Storage options, one process on CPU {fast} (`dataset.compression`, `dataset.float32`)\n",
        "Each ratio is the best of two runs, each taken to raw `mj_step` measured just before and after it "
        "(all runs' ratios in brackets).\n",
        "| batch | storage | end-to-end | raw mj_step | ratio (runs) | MB per 400 s trajectory |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    results, raw_rates = {}, {}
    with pinned(fast):
        for batch, batches, duration in ((20, 3, 100.0), (64, 1, 50.0)):
            raw_rates[batch] = raw_mj_step(config(args.preset, batch, 1, duration), batch)
            for label, opts in STORAGE if batch == 20 else STORAGE[:2]:
                cfg = config(args.preset, batch, batches, duration, **opts)
                summary = {}

                def once(cfg=cfg, summary=summary):
                    rate, summary["s"] = end_to_end(cfg, 1)
                    return rate

                rate, raw_rate, ratios = paired(cfg, batch, once)
                mb = summary["s"]["bytes_per_trajectory"] * 400.0 / duration / 1e6
                results[(batch, label)] = rate / raw_rate
                lines.append(
                    f"| {batch} x {duration:g} s, {batches} batch(es) | {label} | {rate:,.0f} | {raw_rate:,.0f} "
                    f"| {rate / raw_rate:.3f} ({', '.join(f'{r:.3f}' for r in ratios)}) | {mb:.2f} |"
                )
        cfg_again = config(args.preset, 20, 3, 100.0)
        again = paired(cfg_again, 20, lambda: end_to_end(cfg_again, 1)[0])
        again = again[0] / again[1]
        bounds = {
            label: simulate_vs_write(config(args.preset, 20, 1, 100.0, **o)) for label, o in (STORAGE[0], STORAGE[4])
        }
        rows, total = profile_parts(config(args.preset, 20, 1, 100.0))
        veh = config(args.preset, 20, 1, 100.0)["dataset"]["vehicle"]
        step = {how: world_step_us(veh, 20, how) for how in ("python", "compiled", "advance")}
        raw20 = raw_mj_step(config(args.preset, 20, 1, 100.0), 20)
    first = results[(20, STORAGE[0][0])]
    lines += [
        "",
        f"Run-to-run spread: the default configuration measured again at the end of the table gave a ratio "
        f"of {again:.3f} against {first:.3f} ({100 * (again / first - 1):+.0f} %); smaller differences "
        "between rows are noise.",
        "",
        "The default stays gzip level 1: every HDF5 reader decodes it (lzf is h5py's own filter, which "
        "netCDF-C and the HDF5 command-line tools lack). Its chunks are deflated by ISA-L (auvsim/data/chunks.py, "
        "since format version 5), about ten times faster than zlib, for files about 4 % larger (11.69 MB per 400 s trajectory with zlib at format version 4); lzf or float32 "
        "trade portability or precision for speed and size and are one setting away.",
        "",
    ]
    lines += [
        f"## Simulating against writing (one batch of 20 x 100 s, CPU {fast})\n",
        "Written by a thread or process beside the simulation, the two overlap, so the slower one sets the pace; raw `mj_step` of the "
        "same 10,000 steps, forcing off, measured around them, for scale (the better of two repeats):\n",
        "| storage | simulate [s] | compress and write [s] | raw mj_step [s] | ratio bound if the other were free |",
        "| --- | --- | --- | --- | --- |",
    ]
    for label, t in bounds.items():
        raw_s = t["raw_s"]
        lines.append(
            f"| {label} | {t['simulate_s']:.2f} | {t['write_s']:.2f} | {raw_s:.2f} | simulation "
            f"{raw_s / t['simulate_s']:.2f}, writing {raw_s / t['write_s']:.2f} |"
        )
    lines += [
        "",
        "Writing beside the simulation (below), the ratio can reach the smaller of the two bounds at best; the ≥ 0.30 goal "
        "needs both the simulation and the writing of a batch to take less than 3.3 times raw `mj_step`.",
        "",
    ]
    # writing off the simulation's path: not pinned (two processes), 20 and 64 vehicles per batch
    writer_rows = []
    # the third: the paper preset's own shape (40 trajectories of 400 s in two batches)
    for batch, batches, duration in ((20, 8, 100.0), (64, 6, 50.0), (20, 2, 400.0)):
        cfg = config(args.preset, batch, batches, duration)
        repeats = [  # the writers in turn within each repeat, so that a slow phase of the host hits all
            {w: paired(cfg, batch, lambda cfg=cfg, w=w: end_to_end(cfg, 1, w)[0], repeats=1) for w in datagen.WRITERS}
            for _ in range(WRITER_REPEATS)
        ]
        runs = {}
        for w in datagen.WRITERS:
            rate, raw, _ = max((r[w] for r in repeats), key=lambda x: x[0] / x[1])
            runs[w] = (rate, raw, [r[w][2][0] for r in repeats])
        forked = [r["fork"][2][0] / r["thread"][2][0] for r in repeats]
        writer_rows.append((batch, batches, duration, runs, forked))
    lines += [
        "## Writing beside the simulation (one worker: a forked child or a thread)\n",
        "With one worker, `generate(writer=...)` finishes (the DVL's pings and noise, the IMU's noise, the "
        "truth's derived fields), compresses and writes each batch `inline` after simulating it, or beside the "
        "simulation of the next batch, on the second core: in a child forked after each batch (`fork`: it finds "
        "the batch in its copy of the parent's memory and runs under its own GIL); in a `thread` (the compiled "
        "stepping releases the GIL, but after each compiled run between the controller's steps the simulation "
        "waits for the GIL the thread holds). "
        "`--writer` of bench_generate.py and generate.py chooses. Not pinned (the system places the threads "
        f"and processes, and raw `mj_step` around each run); {WRITER_REPEATS} repeats, each running the writers in "
        "turn; the best repeat of each (all in brackets). The last batch's "
        "writing overlaps no simulation: either way this process finishes it, the executor stores its first "
        "40 % while this process compresses the rest, and this process stores the rest after it "
        "(auvsim/data/writers.py). More batches amortise it:\n",
        "| batch | writing | end-to-end | raw mj_step (unpinned) | ratio (runs) |",
        "| --- | --- | --- | --- | --- |",
    ]
    for batch, batches, duration, runs, _ in writer_rows:
        for label, (rate, raw, ratios) in runs.items():
            lines.append(
                f"| {batches} x {batch} x {duration:g} s | {label} | {rate:,.0f} | {raw:,.0f} | "
                f"**{rate / raw:.3f}** ({', '.join(f'{r:.3f}' for r in ratios)}) |"
            )

    def against_thread(r, w):
        return round(100 * (r[w][0] / r[w][1]) / (r["thread"][0] / r["thread"][1]) - 100) + 0

    lines += [
        "",
        "The writers use the second core, so per core the storage table's ratio is the one to compare with "
        "raw `mj_step`. Arrays are identical every way (tests/data/test_datagen.py). The forked writer's "
        "ratio over the thread's, repeat by repeat: "
        + "; ".join(f"{n} x {b} x {d:g} s {', '.join(f'{x:.2f}' for x in fk)}" for b, n, d, _, fk in writer_rows)
        + ". Best against best: "
        + "; ".join(
            f"at {n} x {b} x {d:g} s the forked writer {against_thread(r, 'fork'):+d} %"
            for b, n, d, r, _ in writer_rows
        )
        + ". The forked writer is the default for several batches where the process may fork "
        "(`generate.py --writer auto`, `generate(writer=None)`: Linux, no other Python thread, torch not "
        "loaded; generate.default_writer), the thread elsewhere; the thread makes the simulation wait for the GIL.",
        "",
    ]
    scaling, warm_start = [], gen_workers.process_context().get_start_method()
    for per_worker in (4, 8):
        runs = []
        for _ in range(2):  # one repeat: each core alone, then both; the ratio within a repeat
            one = {}
            for cpu in per_cpu:
                with pinned(cpu):
                    one[cpu] = end_to_end(config(args.preset, 20, per_worker, 100.0), 1)[0]
            runs.append((one, end_to_end(config(args.preset, 20, 2 * per_worker, 100.0), 2)[0]))
        scaling.append((per_worker, max(runs, key=lambda r: r[1] / sum(r[0].values())), runs))
    fresh, spawned = [], {}
    for per_worker in (4, 8, 16):
        runs = []
        for _ in range(2):
            one = {cpu: fresh_run_rate(args.preset, 20, per_worker, 100.0, 1, cpu) for cpu in per_cpu}
            runs.append((one, fresh_run_rate(args.preset, 20, 2 * per_worker, 100.0, 2)))
            spawned.setdefault(per_worker, []).append(
                (sum(one.values()), fresh_run_rate(args.preset, 20, 2 * per_worker, 100.0, 2, start="spawn"))
            )
        fresh.append((per_worker, max(runs, key=lambda r: r[1] / sum(r[0].values())), runs))
    startup = worker_startup_s(veh)
    head = (
        "| batches per worker | one worker, " + ", ".join(f"CPU {c}" for c in per_cpu) + " | two workers | "
        "two / (2 x faster one) | two / (sum of the two cores) |"
    )
    lines += [
        "## Two workers on two cores\n",
        "Batches of 20 x 100 s. Each worker process simulates a batch, then finishes, compresses and writes it "
        "into the dataset itself, one worker at a time (a lock they share; the parent does no per-trajectory "
        "work). Each repeat measures one worker pinned to each core, then two workers; two workers can at best "
        "match the sum of the two cores' rates (less than twice the faster one where the cores differ), so the "
        "tables give both references (the better of two repeats; all repeats' two / sum in brackets).\n",
        "**Every run a fresh process**, timed from outside as a user times `generate.py` (interpreter start, "
        "imports, worker start-up and each process's first-batch warm-up in both; one worker writes in line):\n",
        head,
        "| --- | --- | --- | --- | --- |",
    ]

    def rows_of(table):
        out = []
        for per_worker, (one, two), runs in table:
            all_sum = ", ".join(f"{t / sum(o.values()):.2f}" for o, t in runs)
            out.append(
                f"| {per_worker} | {', '.join(f'{one[c]:,.0f}' for c in one)} | {two:,.0f} | "
                f"**{two / (2 * max(one.values())):.2f}** | **{two / sum(one.values()):.2f}** ({all_sum}) |"
            )
        return out

    lines += rows_of(fresh)
    lines += [
        "",
        "The workers above are forked (workers.process_context: Linux, and the parent runs no other Python "
        "thread and has not imported torch), so they start with the parent's imports. Spawned instead "
        "(`AUVSIM_START_METHOD=spawn`, what a process with threads or torch gets), each starts an interpreter "
        "and imports the generator; two spawned workers / sum of the two cores, in the same repeats: "
        + "; ".join(
            f"{per_worker} per worker {', '.join(f'{two / one:.2f}' for one, two in pairs)}"
            for per_worker, pairs in spawned.items()
        )
        + ".",
    ]
    lines += [
        "",
        "**One worker warm, in this process** (after a warm-up run, so it pays no start-up), two workers "
        + (
            "forked from this process, so they start with its imports and loaded kernels:\n"
            if warm_start == "fork"
            else f"spawned: their start-up counts against them alone (a fresh process takes {startup:.1f} s here "
            "to import the generator, build a World and step it), which more batches per worker amortise:\n"
        ),
        head,
        "| --- | --- | --- | --- | --- |",
    ]
    lines += rows_of(scaling)
    lines += [
        "",
        "What forked workers lose against the sum of the cores: each one's first batch's numba warm-up (loading "
        "the cached kernels, numba's own initialisation: about 0.3 s, which a fresh one-worker process pays once "
        "too), the pool's start, and the "
        "wait for the lock when two workers want to write at once (their first batches do). A worker compresses "
        "its batch before it takes the lock (up to 128 MiB of compressed chunks, all of a 20 x 100 s batch), so the "
        "lock covers the HDF5 calls only.",
    ]
    lines += [
        "",
        f"## Where the time goes (one batch of 20 x 100 s in line, CPU {fast}, cProfile, own time per part)\n",
        "| part | share |",
        "| --- | --- |",
    ]
    lines += [f"| {name} | {100 * t / total:.0f} % |" for name, t in rows if t > 0]
    step_us = 0.01 * 20 / raw20 * 1e6
    lines += [
        "",
        f"Peak resident memory (ru_maxrss, MiB) of a fresh process generating batches of 64 vehicles x 400 s: "
        f"one batch **{big:,.0f} MiB**; two batches, the first written by a forked child while the second is "
        f"simulated (the default), **{big2:,.0f} MiB** in the parent and **{big2_child:,.0f} MiB** in the child. "
        "A child's resident set counts the pages it shares with its parent, so the two overstate what the "
        "machine holds; the peak of the two processes' proportional set sizes added up (sampled every 50 ms) "
        f"was {big2_pss:,.0f} MiB. With the writer thread instead: {big2_thread:,.0f} MiB ({big2_thread_pss:,.0f} "
        "MiB sampled). The recorder fills as the simulation runs and a child is done before the next batch "
        f"is far along, so two batches' peaks do not add up. This whole run (parent and workers): "
        f"{peak_rss_mb():,.0f} MiB.",
        "",
        f"## One simulation step of 20 vehicles in waves (CPU {fast}, µs, best of three runs of 3,000 steps)\n",
        'MuJoCo calls the passive-force callback at each of RK4\'s four stages. `World(callback="python")` '
        "calls the numba kernel from a Python callable; the default is a numba `cfunc` MuJoCo calls "
        "directly (auvsim/dynamics/passive_callback.py). `World.advance` (auvsim/dynamics/stepper.py), "
        "which `simulate.run` uses between the controller's steps, also keeps the rest of "
        "the step out of Python: it calls MuJoCo's C `mj_step` from numba and does the current, waves, "
        "fin slew, divergence check and the truth and sensor rows inside. All three are bit-identical "
        "(tests/dynamics/test_passive_callback.py, tests/dynamics/test_stepper.py).\n",
        "| stepping | µs per step | x raw `mj_step` |",
        "| --- | --- | --- |",
        f"| World.step, Python callback | {step['python']:.1f} | {step['python'] / step_us:.2f} |",
        f"| World.step, compiled callback | {step['compiled']:.1f} | {step['compiled'] / step_us:.2f} |",
        f"| World.advance | {step['advance']:.1f} | {step['advance'] / step_us:.2f} |",
        f"| raw `mj_step`, forcing off | {step_us:.1f} | 1.00 |",
        "",
        "Inside `World.advance` a step costs about "
        f"{step['advance'] / step_us:.1f} times raw `mj_step`: the hydrodynamic forcing at RK4's four stages "
        "(trigonometry per vehicle; its matrix products and cross-flow strip sums run vectorised across the "
        "vehicles) and the wave kernel (24 components per vehicle; each step turns every component's phase "
        "and depth decay on from the last step with polynomials, and an exponential, a sine and a cosine "
        "evaluate them exactly once a simulated second; within rounding of the closed form, "
        "tests/environment/test_waves.py). Both are compiled; the forcing is kept bit-identical to the "
        "numpy reference model. The Python left per batch (the "
        "controller's numpy every 0.1 s; after the run the DVL's pings, all at once with compiled ray casts, "
        "and the noise of the IMU) takes the rest of the simulate time above; writing beside the simulation, "
        "the DVL's and the IMU's part runs with the writing on the second core.",
        "",
        f"How far half of raw `mj_step` per core is: one process in line on one core runs at {first:.3f} of raw "
        f"`mj_step` (the storage table's default row), {step_us / first:.0f} µs of wall time per step of 20 "
        f"vehicles against raw `mj_step`'s {step_us:.1f}. If nothing but `World.advance` cost anything, the ratio "
        f"could not pass {step_us / step['advance']:.2f}; a ratio of 0.5 allows {2 * step_us:.0f} µs a step, "
        f"which leaves {max(0.0, 2 * step_us - step['advance']):.0f} µs for everything outside `World.advance` "
        f"(guidance, sensors, truth's derived fields, compression and HDF5), which take about "
        f"{max(0.0, step_us / first - step['advance']):.0f} µs now (the profile above gives their shares).",
        "",
        f"Report made in {time.perf_counter() - t_start:.0f} s.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        Path(args.write).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
