"""Generation benchmark (not a test): end-to-end dataset generation vs raw mj_step.

    python benchmarks/bench_generate.py [--preset paper] [--batch 20] [--duration 100]

Prints, measured in this run: the end-to-end generation rate of one worker
(simulated vehicle-seconds per wall second: dynamics, autopilots, guidance,
sensors, ground truth, HDF5 writing), the raw mj_step rate of the same
batched MuJoCo model with the forcing off (in the same units), their ratio,
and the HDF5 bytes per trajectory (scaled to the preset's duration).
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import mujoco

from auvsim import datagen
from auvsim.config import load_preset, validate_config
from auvsim.terrain import Seabed
from auvsim.world import World


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--batch", type=int, default=20, help="vehicles per batch (one worker)")
    ap.add_argument("--duration", type=float, default=100.0, help="simulated seconds per trajectory")
    args = ap.parse_args(argv)
    raw = load_preset(args.preset)
    full_duration = raw["dataset"]["duration_s"]
    raw["dataset"].update(trajectories=args.batch, batch_size=args.batch, duration_s=args.duration)
    raw.setdefault("dvl", {})["outages"] = [o for o in raw.get("dvl", {}).get("outages", [])
                                            if o["end_s"] <= args.duration]
    cfg = validate_config(raw)
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "bench.h5"
        t0 = time.perf_counter()
        summary = datagen.generate(cfg, out, workers=1, progress=False)
        wall = time.perf_counter() - t0
    gen_rate = args.batch * args.duration / wall
    ds = cfg["dataset"]
    w = World(ds["vehicle"], n=args.batch, dt=ds["dt_s"], seabed=Seabed(datagen.seabed_config(cfg)), hydro=False)
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(w.model, w.data)
    raw_rate = n * ds["dt_s"] * args.batch / (time.perf_counter() - t0)
    per_traj = summary["bytes_per_trajectory"] * full_duration / args.duration
    print(f"preset {args.preset}, vehicle {ds['vehicle']}, {args.batch} vehicles per batch, "
          f"{args.duration:g} s each, dt {ds['dt_s']} s, one worker")
    print(f"end-to-end generation: {gen_rate:10,.0f} simulated vehicle-s per wall s (incl. HDF5 writing)")
    print(f"raw mj_step, same model: {raw_rate:10,.0f} simulated vehicle-s per wall s (forcing off)")
    print(f"ratio generation / raw: {gen_rate / raw_rate:10.3f}")
    print(f"HDF5 per trajectory:    {per_traj / 1e6:10.2f} MB for {full_duration:g} s "
          f"(measured {summary['bytes_per_trajectory'] / 1e6:.2f} MB for {args.duration:g} s)")


if __name__ == "__main__":
    main()
