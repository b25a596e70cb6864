"""What a navigation-grid filter update costs (not a test): the numbers behind docs/stress_and_navigation.md.

    python benchmarks/navigation_update.py [--estimator out/seeds/s0/hybrid/model.pt]

Measured in this run, best of three:
1. one EKF measurement update of a depth sample (1 row, 15 states) and of a bridge velocity change
   (3 rows, 21 states): navigation.ekf_update.update_numpy (the equations in numpy) against the
   compiled ekf_update.update, in µs per update;
2. with --estimator, one single-window prediction of that checkpoint (what the filter asks for at
   each outage ping) with torch on 1 and on 2 intra-op threads, in ms per call (on 2 cores, with
   nothing else running; the navigation grid runs two such workers at once).
The last line is one JSON object with these numbers.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from auvsim.navigation import ekf_update
from auvsim.navigation.strapdown import exp_so3


def best_per_call(f, calls: int, repeats: int = 3) -> float:
    """Seconds per call of f, the best of `repeats` loops of `calls` calls."""
    out = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            f()
        out = min(out, (time.perf_counter() - t0) / calls)
    return out


def update_us(n: int, m: int, calls: int = 2000) -> dict:
    """µs per update, numpy and compiled, of an m-row measurement of an n-state filter (no gate)."""
    rng = np.random.default_rng(0)
    A = rng.normal(size=(n, n)) * 0.1
    P0 = A @ A.T + np.eye(n) * 1e-3
    H, R, r = rng.normal(size=(m, n)), np.eye(m) * 0.01, rng.normal(size=m) * 1e-3
    state = [np.zeros(3), np.ones(3), exp_so3(np.array([0.1, 0.2, 0.3])), np.zeros(3), np.zeros(3)]
    state += [np.ones(3), exp_so3(np.array([0.3, 0.2, 0.1]))]
    out = {}
    for name, f in (("numpy", ekf_update.update_numpy), ("compiled", ekf_update.update)):
        P = P0.copy()
        f(P, H, R, r, -1.0, *state)  # compiled once
        out[name] = 1e6 * best_per_call(lambda: f(P0.copy(), H, R, r, -1.0, *state), calls)
    return out


def predict_ms(spec: str, calls: int = 300) -> dict:
    """ms per single-window prediction of a checkpoint with torch on 1 and 2 threads."""
    import torch

    from auvsim.estimation.interface import load_estimator

    est = load_estimator(spec)
    n = int(getattr(est, "window", None) or 10)
    X = np.random.default_rng(0).normal(size=(1, n, 3)) * 0.1 + [1.5, 0.0, 0.0]  # body FRD [m/s]
    t, valid = np.arange(n, dtype=float)[None], np.ones((1, n), bool)  # stamps [s]
    before, out = torch.get_num_threads(), {}
    try:
        for threads in (1, 2):
            torch.set_num_threads(threads)
            est.predict(X, t, valid)
            out[f"{threads}_thread"] = 1e3 * best_per_call(lambda: est.predict(X, t, valid), calls)
    finally:
        torch.set_num_threads(before)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--estimator", help="a checkpoint to time single-window predictions of")
    args = ap.parse_args(argv)
    result = {"depth_update_us": update_us(15, 1), "bridge_update_us": update_us(21, 3)}
    for k in ("depth_update_us", "bridge_update_us"):
        v = result[k]
        print(f"{k:18s} numpy {v['numpy']:8.1f} µs, compiled {v['compiled']:6.1f} µs")
    if args.estimator:
        result["predict_ms"] = predict_ms(args.estimator)
        v = result["predict_ms"]
        print(f"single-window predict: 1 thread {v['1_thread']:.3f} ms, 2 threads {v['2_thread']:.3f} ms")
    print(json.dumps({k: {a: round(b, 3) for a, b in v.items()} for k, v in result.items()}))


if __name__ == "__main__":
    main()
