"""Training and inference benchmark (not a test): the CNN-LSTM on the CPU.

    python benchmarks/bench_training.py [--windows 8000] [--threads 1] [--epochs 3]

Prints, measured in this run on random DVL windows of the default shape
(N = 10 samples × 3 axes, 1 Hz stamps): training throughput of the real
training loop (`auvsim.training.loop.fit`: Adam, MSE, paper batch 16, and batch 256) in
windows per second, and inference latency of `CNNLSTMEstimator.predict`
(normalisation and de-normalisation included) per window at batch 1 and per
batch of 1024, beside the least-squares baseline on the same windows.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from auvsim.estimation.cnn_lstm import CNNLSTMConfig, CNNLSTMEstimator
from auvsim.estimation.least_squares import LeastSquares
from auvsim.training.data import Windows
from auvsim.training.loop import TrainConfig, fit


def random_split(m: int, n: int, rng) -> Windows:
    """m windows of n DVL velocities (body FRD, m/s) with accelerations (m/s²) as labels."""
    X = rng.normal([2.0, 0.0, 0.0], [0.4, 0.1, 0.05], (m, n, 3))
    t = np.broadcast_to(np.arange(n, dtype=float), (m, n)).copy()
    valid = np.ones((m, n), bool)
    y = rng.normal(0.0, 0.03, (m, 3))
    return Windows(X, t, valid, y, np.zeros(m, object), np.arange(m))


def time_call(fn, repeats: int) -> float:
    """Median wall seconds of fn() over `repeats` calls (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=int, default=8000, help="training windows")
    ap.add_argument("--epochs", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads (training uses 1 by default)")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    cfg = CNNLSTMConfig()
    train, val = random_split(args.windows, cfg.window, rng), random_split(1000, cfg.window, rng)
    print(
        f"CNN-LSTM (window {cfg.window}, {cfg.filters} filters, 2 x LSTM({cfg.lstm_hidden})), "
        f"{sum(p.numel() for p in CNNLSTMEstimator(cfg).model.parameters()):,} parameters, "
        f"torch {torch.__version__}, {args.threads} thread(s)"
    )
    for batch in (16, 256):
        est = CNNLSTMEstimator(cfg, seed=0)
        hist = fit(
            est,
            train,
            val,
            TrainConfig(epochs=args.epochs, batch=batch, patience=args.epochs, threads=args.threads),
            progress=False,
        )
        print(
            f"training, batch {batch:4d}: {hist['windows_per_s']:10,.0f} windows/s "
            f"({args.windows} windows x {len(hist['epoch_s'])} epochs, validation pass included)"
        )
    est = CNNLSTMEstimator(cfg, seed=0)
    est.set_normalisation(train.X, train.valid, train.y)
    one = train.subset(np.arange(len(train)) < 1)
    big = train.subset(np.arange(len(train)) < 1024)
    lat1 = time_call(lambda: est.predict(one.X, one.t, one.valid), 200)
    latb = time_call(lambda: est.predict(big.X, big.t, big.valid), 20)
    ls = LeastSquares(4)
    ls1 = time_call(lambda: ls.predict(one.X, one.t, one.valid), 200)
    lsb = time_call(lambda: ls.predict(big.X, big.t, big.valid), 20)
    print(f"inference CNN-LSTM, batch    1: {lat1 * 1e3:8.3f} ms per window")
    print(f"inference CNN-LSTM, batch 1024: {latb * 1e3:8.3f} ms per batch = {latb / 1024 * 1e6:7.2f} us per window")
    print(f"least squares (N=4), batch    1: {ls1 * 1e3:8.3f} ms per window")
    print(f"least squares (N=4), batch 1024: {lsb * 1e3:8.3f} ms per batch = {lsb / 1024 * 1e6:7.2f} us per window")
    print(f"ratio CNN-LSTM / least squares per window at batch 1024: {latb / lsb:8.1f}")


if __name__ == "__main__":
    main()
