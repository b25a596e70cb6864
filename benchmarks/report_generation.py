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
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_generate import end_to_end, peak_rss_mb, raw_mj_step  # noqa: E402

from auvsim.data import generate as datagen
from auvsim.data.config import load_preset, validate_config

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
        "HDF5 writing (h5py, compression, checksums)",
        ("h5py", "write_trajectory", "annotate_dataset", "attach_time_scale", "_axis_scale", "data/schema.py"),
    ),
    ("mj_step (MuJoCo RK4, contact off; the compiled forcing callback runs inside it)", ("mj_step",)),
    ("hydrodynamic forcing called from Python (evaluate, divergence check)", ("dynamics/kernel.py",)),
    ("waves (numba kernel)", ("waves.py",)),
    ("ocean current update", ("current.py",)),
    ("guidance and autopilots", ("maneuvers.py", "autopilot.py")),
    ("DVL, IMU and depth sensors", ("sensors/",)),
    ("truth recording", ("truth.py",)),
    ("world step loop, checks, kinematics", ("world.py", "simulate.py", "frames.py", "frames_jit.py")),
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
        for name, keys in PARTS:
            if any(k in where for k in keys):
                parts[name] += tt
                break
        else:
            other += tt
    rows = sorted(parts.items(), key=lambda kv: -kv[1]) + [("other (numpy, Python)", other)]
    return rows, total


def batch_memory_mb(preset: str, batch: int, duration: float) -> float:
    """Peak RSS [MB] of a fresh process that generates one batch (the largest child's ru_maxrss)."""
    import resource
    import subprocess

    code = (
        "import sys, tempfile; sys.path.insert(0, 'benchmarks'); from report_generation import config; "
        "from auvsim.data import generate as datagen; d = tempfile.mkdtemp(); "
        f"datagen.generate(config({preset!r}, {batch}, 1, {duration}), d + '/m.h5', progress=False)"
    )
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).resolve().parent.parent)
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return max(after, before) / 1024.0


def simulate_vs_write(cfg: dict, repeats: int = 2) -> dict:
    """Wall seconds to simulate one batch (datagen.simulate_batch) and to compress and write it
    (datagen.stage, what the writer process does), best of `repeats` each, in this process."""
    specs = datagen.plan(cfg)
    sim = write = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        results = datagen.simulate_batch(cfg, specs)
        sim = min(sim, time.perf_counter() - t0)
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            datagen.stage(cfg, specs, results, str(Path(d) / "s.h5"))
            write = min(write, time.perf_counter() - t0)
    return {"simulate_s": sim, "write_s": write}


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


def world_step_us(vehicle: str, n: int, callback: str, steps: int = 3000, repeats: int = 3) -> float:
    """Wall time of one World.step (RK4: four forcing evaluations) for n vehicles in waves [µs], best of
    `repeats`, with the compiled or the Python passive-force callback."""
    from auvsim.dynamics.world import World
    from auvsim.environment.waves import WaveConfig

    w = World(vehicle, n=n, callback=callback, waves=WaveConfig(significant_height_m=0.6, peak_period_s=5.0))
    w.set_state(v_b=[2.0, 0.0, 0.0])
    w.set_controls(0.1, 0.05, 600)
    best = float("inf")
    with w.stepping():
        w.step(100)
        for _ in range(repeats):
            t0 = time.perf_counter()
            w.step(steps)
            best = min(best, (time.perf_counter() - t0) / steps * 1e6)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--write", help="markdown report path (e.g. docs/benchmarks.md)")
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    big = batch_memory_mb(args.preset, 64, 400.0)  # first: no other child has run yet
    end_to_end(config(args.preset, 1, 1, 2.0), 1)  # warm-up (numba caches)
    lines = [
        f"# Generation speed\n\nWritten by `python benchmarks/report_generation.py --write docs/benchmarks.md` "
        f"on {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; every number below is from that one run. Rates are simulated "
        "vehicle-seconds per wall second; `ratio` is end-to-end generation (dynamics, waves, guidance, "
        "sensors, truth at 100 Hz, HDF5 writing) over raw `mj_step` of the same batched model with the "
        "forcing off (same integrator, best of three), one worker. Also: `python benchmarks/bench_generate.py "
        "--batch 20 --duration 100` prints one configuration with a JSON last line.\n",
        "## Storage options (`dataset.compression`, `dataset.float32`)\n",
        "| batch | storage | end-to-end | raw mj_step | ratio | MB per 400 s trajectory |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    results, raw_rates = {}, {}
    for batch, batches, duration in ((20, 3, 100.0), (64, 1, 50.0)):
        raw_rate = raw_rates[batch] = raw_mj_step(config(args.preset, batch, 1, duration), batch)
        for label, opts in STORAGE if batch == 20 else STORAGE[:2]:
            cfg = config(args.preset, batch, batches, duration, **opts)
            rate, summary = end_to_end(cfg, 1)
            mb = summary["bytes_per_trajectory"] * 400.0 / duration / 1e6
            results[(batch, label)] = rate
            lines.append(
                f"| {batch} x {duration:g} s, {batches} batch(es) | {label} | {rate:,.0f} | {raw_rate:,.0f} "
                f"| {rate / raw_rate:.3f} | {mb:.2f} |"
            )
    again, _ = end_to_end(config(args.preset, 20, 3, 100.0), 1)
    first = results[(20, STORAGE[0][0])]
    lines += [
        "",
        f"Run-to-run spread on this machine: the default configuration measured again at the end of the "
        f"table gave {again:,.0f} against {first:,.0f} ({100 * (again / first - 1):+.0f} %); differences "
        "smaller than that between rows are noise.",
        "",
    ]
    lines += [
        "",
        "The default stays gzip level 1: every HDF5 reader decodes it (lzf is h5py's own filter, which "
        "netCDF-C and the HDF5 command-line tools lack); lzf or float32 trade portability or precision "
        "for speed and size and are one setting away.",
        "",
    ]
    cfg1 = config(args.preset, 20, 4, 100.0)
    scaling = []
    for per_worker in (4, 8):
        ones, twos = [], []
        for _ in range(2):  # best of two each: the machine's other load varies
            ones.append(end_to_end(config(args.preset, 20, per_worker, 100.0), 1)[0])
            twos.append(end_to_end(config(args.preset, 20, 2 * per_worker, 100.0), 2)[0])
        scaling.append((per_worker, ones, twos))
    startup = worker_startup_s(cfg1["dataset"]["vehicle"])
    lines += [
        "## Two workers on two cores\n",
        "Batches of 20 x 100 s, best of two runs each; worker start-up included (a fresh process takes "
        f"{startup:.1f} s here to import the generator, build a World and step it: imports, numba caches, "
        "the compiled callback), which more batches per worker amortise; each worker compresses its batch "
        "into a staging file, the parent copies the compressed chunks into the dataset.\n",
        "| batches per worker | one worker | two workers | two / (2 x one) |",
        "| --- | --- | --- | --- |",
    ]
    for per_worker, ones, twos in scaling:
        one, two = max(ones), max(twos)
        lines.append(
            f"| {per_worker} | {one:,.0f} ({', '.join(f'{x:,.0f}' for x in ones)}) | {two:,.0f} "
            f"({', '.join(f'{x:,.0f}' for x in twos)}) | **{two / (2 * one):.2f}** |"
        )
    lines.append("")
    cfg6 = config(args.preset, 20, 6, 100.0)
    offs, ons = [], []
    for _ in range(2):
        offs.append(end_to_end(cfg6, 1, False)[0])
        ons.append(end_to_end(cfg6, 1, True)[0])
    raw6 = raw_rates[20]  # the same 20-vehicle model as the storage table, measured there
    off, on = max(offs), max(ons)
    lines += [
        "## Writing off the simulation's path (one worker and a writer process)\n",
        "With one worker and several batches, `generate` (by default, from 20,000 simulated vehicle-seconds "
        "on a machine with more than one CPU) hands each simulated batch to a writer process, which compresses it into a staging file "
        "while the next batch is simulated; the parent copies the compressed chunks (`writer_process` of "
        "`generate`, `--writer` of bench_generate.py). Six batches of 20 x 100 s, best of two runs each:\n",
        "| writing | end-to-end | ratio to raw mj_step (as measured for the storage table) |",
        "| --- | --- | --- |",
        f"| in line (one process) | {off:,.0f} | {off / raw6:.3f} |",
        f"| writer process (a second core) | {on:,.0f} | {on / raw6:.3f} |",
        "",
        f"The writer process gains {100 * (on / off - 1):+.0f} % (runs: in line "
        f"{', '.join(f'{x:,.0f}' for x in offs)}, writer {', '.join(f'{x:,.0f}' for x in ons)}); it uses a second "
        "core, so the per-core ratio of the table above is the fair comparison with raw `mj_step`. Arrays are "
        "identical either way (tests/data/test_datagen.py).",
        "",
    ]
    cfg_b = config(args.preset, 20, 1, 100.0)
    veh_s = 20 * 100.0
    raw_s = veh_s / raw_rates[20]
    lines += [
        "## Simulating against writing (one batch of 20 x 100 s)\n",
        "With the writer process the two overlap, so the slower one sets the pace; raw `mj_step` of the "
        "same 10,000 steps, forcing off, for scale (best of two each):\n",
        "| storage | simulate [s] | compress and write [s] | raw mj_step [s] | ratio bound if the other were free |",
        "| --- | --- | --- | --- | --- |",
    ]
    bounds = {}
    for label, opts in (STORAGE[0], STORAGE[4]):
        t = simulate_vs_write(config(args.preset, 20, 1, 100.0, **opts))
        bounds[label] = t
        lines.append(
            f"| {label} | {t['simulate_s']:.2f} | {t['write_s']:.2f} | {raw_s:.2f} | simulation "
            f"{raw_s / t['simulate_s']:.2f}, writing {raw_s / t['write_s']:.2f} |"
        )
    lines += [
        "",
        "The ratio of the storage table can reach the smaller of the two bounds at best (on two cores, "
        "with the writer process); the ≥ 0.30 goal needs both the simulation and the writing of a "
        "batch to take less than 3.3 times raw `mj_step`.",
        "",
    ]
    rows, total = profile_parts(cfg_b)
    lines += [
        "## Where the time goes (one batch of 20 x 100 s, cProfile, own time per part)\n",
        "| part | share |",
        "| --- | --- |",
    ]
    lines += [f"| {name} | {100 * t / total:.0f} % |" for name, t in rows if t > 0]
    veh = cfg1["dataset"]["vehicle"]
    py_us, cf_us = world_step_us(veh, 20, "python"), world_step_us(veh, 20, "compiled")
    raw20 = raw_mj_step(cfg1, 20)
    step_us = cfg1["dataset"]["dt_s"] * 20 / raw20 * 1e6
    lines += [
        "",
        f"Peak resident memory: one batch of 64 vehicles x 400 s, generated alone in a fresh process, "
        f"**{big:,.0f} MB**; this whole run (parent and workers) {peak_rss_mb():,.0f} MB.",
        "",
        "## The passive-force callback: compiled against Python\n",
        "MuJoCo calls the passive-force callback at each of RK4's four stages. `World(callback=...)`: "
        "`python` is a Python callable that calls the numba kernel; `compiled` (the default) is a numba "
        "`cfunc` MuJoCo calls directly, which finds the World's arrays through a table of addresses "
        "(auvsim/dynamics/passive_callback.py; bit-identical states, tests/dynamics/test_passive_callback.py). "
        "One `World.step` of 20 vehicles in waves, best of three runs of 3,000 steps:\n",
        "| callback | µs per step | raw `mj_step`, forcing off |",
        "| --- | --- | --- |",
        f"| python | {py_us:.1f} | {step_us:.1f} |",
        f"| compiled | {cf_us:.1f} | {step_us:.1f} |",
        "",
        f"The compiled callback takes {100 * (1 - cf_us / py_us):.0f} % off each world step ({py_us - cf_us:.1f} µs).",
        "",
        "What limits the ratio now: writing (with gzip, the bound of the table above) and the Python "
        "around each 10 ms step — the truth sample at 100 Hz "
        "(pose, commands, the captured evaluation, the recorder), the wave and current updates, the fin "
        "slew limit and the divergence check, then guidance every 0.1 s and the sensors at their rates. "
        f"Raw `mj_step` of 20 vehicles takes {step_us:.0f} µs per step here, so each microsecond of "
        f"Python per step costs about {100 / step_us:.0f} % of the ratio. Reaching 0.30 needs the step "
        "loop itself compiled (mj_step called from numba through ctypes, truth and sensors recorded "
        "inside it); not done.",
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
