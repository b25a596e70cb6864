"""Dynamics benchmark (not a test): full hydrodynamics vs raw mj_step on the same model.

    python benchmarks/bench_dynamics.py [--seconds 2] [--vehicle remus100_fossen]

Prints, for N = 1 and N = 64 vehicles in one world: vehicle-steps per second
with the full forcing (compiled kernel in MuJoCo's passive callback, RK4),
the raw mj_step rate of the same model with the forcing off, their ratio, and
the rate of the numpy reference forcing for comparison. All figures are
measured in this run on this machine.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from auvsim import frames
from auvsim.dynamics.world import World


def rate(step, seconds: float) -> float:
    """Calls per second of step() over about `seconds` [s] (after a warm-up)."""
    step()
    n, t0 = 0, time.perf_counter()
    while True:
        for _ in range(50):
            step()
        n += 50
        dt = time.perf_counter() - t0
        if dt > seconds:
            return n / dt


def world_with_motion(vehicle: str, n: int, hydro: bool) -> World:
    w = World(vehicle, n=n, hydro=hydro)
    rng = np.random.default_rng(0)
    q = frames.euler_to_quat(rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n), rng.uniform(-3, 3, n))
    w.set_state(pos_ned=[0, 0, 20], q_nb=q, v_b=[1.5, 0, 0], act=[0, 0, 1000])
    w.set_controls(rng.uniform(-0.1, 0.1, n), rng.uniform(-0.05, 0.05, n), 1200)
    return w


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="timing span per figure [s]")
    ap.add_argument("--vehicle", default="remus100_fossen")
    args = ap.parse_args(argv)
    print(f"mujoco {mujoco.__version__}, numpy {np.__version__}, RK4, dt = 0.01 s, vehicle {args.vehicle}")
    print(
        f"{'N':>4} {'full [veh-steps/s]':>20} {'raw mj_step':>14} {'full/raw':>9} {'numpy forcing [veh-evals/s]':>28}"
    )
    for n in (1, 64):
        full = world_with_motion(args.vehicle, n, True)
        raw = world_with_motion(args.vehicle, n, False)
        # raw: MuJoCo alone, no callback installed at all
        r_full = rate(lambda: full.step(1), args.seconds) * n
        r_raw = rate(lambda: mujoco.mj_step(raw.model, raw.data), args.seconds) * n
        ev = full.evaluate()
        hm = full.hydro_model
        r_np = rate(lambda: hm.accelerations(ev.C_nb, ev.v_b, ev.w_b, ev.v_c_b, ev.act), args.seconds) * n
        print(f"{n:>4} {r_full:>20,.0f} {r_raw:>14,.0f} {r_full / r_raw:>9.2f} {r_np:>28,.0f}")


if __name__ == "__main__":
    main()
