"""Where a simulation step of a batch goes (not a test): raw mj_step, compiled stepping, the kernels.

    python benchmarks/step_breakdown.py [--vehicles 20] [--steps 2000]

Measured in one run, best of three, snapir_a18d at 1.5 m/s: raw `mj_step` of the batch with the
forcing off (the floor), the same with the MuJoCo features World disables switched back on
(world.DISABLED_MUJOCO: what they would cost), `World.advance` calm and in waves (Hs 0.6 m, 24
components), the forcing kernel alone (kernel.forcing, called four times a step as RK4's stages
call it, from Python: the call overhead included), the same kernel with 2 cross-flow strips instead
of the vehicle's 40, and the times to store one simulated batch of 100 s trajectories
(store.write_trajectory) and to finish one (RanBatch.finish: the sensors' records; of it the
DVL's pings). Prints each in µs per step (seconds per batch for storing and finishing) and, last,
a JSON line.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from auvsim.data import batches, store
from auvsim.data.config import build_config, load_preset
from auvsim.data.schema import open_for_writing
from auvsim.dynamics.kernel import forcing
from auvsim.dynamics.truth import TruthRecorder
from auvsim.dynamics.world import World, disabled_mujoco_bits
from auvsim.environment.waves import WaveConfig
from auvsim.sensors.common import NO_TAP


def best(f, repeats: int = 3) -> float:
    out = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        out = min(out, time.perf_counter() - t0)
    return out


def moving_world(n: int, waves: bool) -> World:
    w = World(
        "snapir_a18d", n=n, waves=[WaveConfig(significant_height_m=0.6, peak_period_s=6.0)] * n if waves else None
    )
    w.data.act[2::3] = w.data.ctrl[2::3] = 600.0
    w.data.qvel[0::6] = 1.5
    return w


def advance_s(n: int, steps: int, waves: bool) -> float:
    w = moving_world(n, waves)
    rec = TruthRecorder(steps, n, 9.81)
    rows, taps = np.full(steps, -1, np.int64), np.full((1, steps), -1, np.int64)

    def run():
        with w.stepping():
            w.advance(steps, rows, rec.rows(), taps, (NO_TAP,))

    run()  # compiled and cached
    return best(run)


def forcing_s(n: int, steps: int, strips: int | None = None) -> float:
    w = moving_world(n, False)
    d = w.data
    kp = list(w._kparams)
    if strips is not None:
        kp[1] = kp[1][:strips].copy()
    water, wrench = w._forcing_inputs()
    args = (
        d.qpos[w._qpos_slice],
        d.qvel[w._qvel_slice],
        d.act,
        water,
        wrench,
        *kp,
        d.qfrc_passive[w._qvel_slice].copy(),
        *w._out,
    )
    forcing(*args)
    return best(lambda: [forcing(*args) for _ in range(4 * steps)])


def store_batch_s(n: int) -> float:
    raw = load_preset("paper")
    raw["dataset"].update(trajectories=n, batch_size=n, duration_s=100.0)
    raw["dvl"]["outages"] = []
    cfg = build_config(raw)
    specs = batches.plan(cfg)
    records, by_index = batches.simulate_batch(cfg, specs), {s.index: s for s in specs}

    def write():
        with tempfile.TemporaryDirectory() as d, open_for_writing(Path(d) / "w.h5") as f:
            f.create_group("trajectories")
            store.write_records(f, records, by_index, cfg)
            f.flush()

    write()
    return best(write)


def finish_batch_s(n: int) -> tuple[float, float]:
    """(finish, of it the DVL's pings) [s] of one simulated batch of n 100 s trajectories (paper preset):
    RanBatch.finish and, on another run of the same batch, DVL.result alone; best of three each."""
    raw = load_preset("paper")
    raw["dataset"].update(trajectories=n, batch_size=n, duration_s=100.0)
    cfg = build_config(raw)
    specs = batches.plan(cfg)
    finish = dvl = np.inf
    for _ in range(3):
        ran = batches.run_batch(cfg, specs)
        t0 = time.perf_counter()
        ran.finish()
        finish = min(finish, time.perf_counter() - t0)
        ran = batches.run_batch(cfg, specs)
        t0 = time.perf_counter()
        ran.dvl.result()
        dvl = min(dvl, time.perf_counter() - t0)
    return finish, dvl


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, default=20)
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args()
    n, k = args.vehicles, args.steps
    w0, w1 = World("snapir_a18d", n=n, hydro=False), World("snapir_a18d", n=n, hydro=False)
    w1.model.opt.disableflags &= ~disabled_mujoco_bits()
    us = {
        "raw_mj_step": best(lambda: [mujoco.mj_step(w0.model, w0.data) for _ in range(k)]) / k * 1e6,
        "raw_mj_step_all_features": best(lambda: [mujoco.mj_step(w1.model, w1.data) for _ in range(k)]) / k * 1e6,
        "advance_calm": advance_s(n, k, False) / k * 1e6,
        "advance_waves": advance_s(n, k, True) / k * 1e6,
        "forcing_4_stages": forcing_s(n, k) / k * 1e6,
        "forcing_4_stages_2_strips": forcing_s(n, k, strips=2) / k * 1e6,
    }
    for name, v in us.items():
        print(f"{name:28s} {v:8.1f} µs per step of {n} vehicles ({v / us['raw_mj_step']:.2f} x raw mj_step)")
    waves = (us["advance_waves"] - us["advance_calm"]) / (n * 24) * 1e3
    print(f"{'waves, per component':28s} {waves:8.1f} ns per vehicle per step")
    write = store_batch_s(n)
    print(f"{'store one batch':28s} {write:8.3f} s for {n} trajectories of 100 s (store.write_records)")
    fin, dvl = finish_batch_s(n)
    print(f"{'finish one batch':28s} {fin:8.3f} s for {n} trajectories of 100 s (RanBatch.finish)")
    print(f"{'  of it the DVL':28s} {dvl:8.3f} s (DVL.result: ray casts, noise, least squares)")
    print(
        json.dumps(
            {
                **{k2: round(v, 2) for k2, v in us.items()},
                "wave_ns_per_component": round(waves, 1),
                "store_batch_s": round(write, 3),
                "finish_batch_s": round(fin, 3),
                "dvl_batch_s": round(dvl, 4),
            }
        )
    )


if __name__ == "__main__":
    main()
