"""Per-vehicle random streams that do not depend on how vehicles are batched.

Every vehicle (trajectory) owns a seed; its draws come from its own
Generator, so a vehicle simulated alone or at any place in a batch sees the
same numbers. `BlockNormals` keeps that property at the simulation rate by
drawing blocks per vehicle and serving one row per call for all vehicles.
"""
from __future__ import annotations

import numpy as np

SeedLike = int | np.random.SeedSequence


def vehicle_seeds(seed: SeedLike, n: int) -> list[np.random.SeedSequence]:
    """n independent child seeds of `seed`; child i does not depend on n."""
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return [np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key + (i,)) for i in range(n)]


def generators(seeds, purpose: int) -> list[np.random.Generator]:
    """One Generator per seed for a given purpose id (current, IMU, DVL … get distinct streams)."""
    out = []
    for s in seeds:
        ss = s if isinstance(s, np.random.SeedSequence) else np.random.SeedSequence(int(s))
        out.append(np.random.default_rng(np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key + (10_000 + purpose,))))
    return out


class BlockNormals:
    """Standard normal draws [N, dim] per call, each row from its vehicle's own stream."""

    def __init__(self, rngs: list[np.random.Generator], dim: int, block: int = 2048):
        self.rngs = rngs
        self.dim = dim
        self.block = block
        self.buf = np.empty((len(rngs), block, dim))
        self.i = block

    def __call__(self) -> np.ndarray:
        if self.i == self.block:
            for v, g in enumerate(self.rngs):
                self.buf[v] = g.standard_normal((self.block, self.dim))
            self.i = 0
        out = self.buf[:, self.i]
        self.i += 1
        return out
