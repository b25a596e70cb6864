"""Per-vehicle random streams that do not depend on how vehicles are batched.

Every vehicle (trajectory) owns a seed; its draws come from its own
Generator, so a vehicle simulated alone or at any place in a batch sees the
same numbers. `BlockNormals` keeps that property at the simulation rate by
drawing blocks per vehicle and serving one row per call for all vehicles.
"""

from __future__ import annotations

import numpy as np

SeedLike = int | np.random.SeedSequence

# One registry of stream ids. Per-vehicle streams (`generators`): each purpose
# draws from SeedSequence(vehicle entropy, spawn_key + (10_000 + id,)).
# Ids must never be shared; changing one changes the data (bump the dataset
# format version). Waves once shared id 2 with the DVL (format version 1).
STREAMS: dict[str, int] = {
    "current": 1,  # Gauss-Markov current fluctuation
    "dvl": 2,  # DVL beam noise, dropouts, outages
    "imu_noise": 3,  # IMU white noise and bias random walk
    "imu_bias": 4,  # IMU turn-on biases
    "depth": 5,  # depth-sensor noise
    "waves": 6,  # wave component frequencies, directions, phases
}

# Per-trajectory planning streams (SeedSequence(dataset seed, spawn_key=(j, id))).
PLAN_STREAMS: dict[str, int] = {
    "mission": 0,  # mission, current, origin
    "vehicle": 1,  # root of the vehicle's STREAMS above
    "wave_config": 2,  # sea state of the trajectory
    "dvl_errors": 3,  # the trajectory's DVL error terms drawn from the configured ranges
}
SPLIT_STREAM = 2**31  # spawn key of the split permutation


def stream_id(purpose: str) -> int:
    """The id of a named per-vehicle stream (KeyError names the unknown purpose)."""
    try:
        return STREAMS[purpose]
    except KeyError:
        raise KeyError(f"unknown random stream {purpose!r}; known: {sorted(STREAMS)}") from None


def vehicle_seeds(seed: SeedLike, n: int) -> list[np.random.SeedSequence]:
    """n independent child seeds of `seed`; child i does not depend on n."""
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return [np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key + (i,)) for i in range(n)]


def generators(seeds, purpose: str) -> list[np.random.Generator]:
    """One Generator per seed for a named purpose of `STREAMS` (each purpose its own stream)."""
    pid = stream_id(purpose)
    out = []
    for s in seeds:
        ss = s if isinstance(s, np.random.SeedSequence) else np.random.SeedSequence(int(s))
        out.append(np.random.default_rng(np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key + (10_000 + pid,))))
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
        self._refill_if_used()
        out = self.buf[:, self.i]
        self.i += 1
        return out

    def _refill_if_used(self) -> None:
        if self.i == self.block:
            for v, g in enumerate(self.rngs):
                self.buf[v] = g.standard_normal((self.block, self.dim))
            self.i = 0

    def rows(self, k: int) -> tuple[np.ndarray, int, int]:
        """For compiled consumers: (buffer [N, block, dim], first unused row, rows usable now, at most k).
        Taking them (`take`) gives the same numbers as that many calls."""
        self._refill_if_used()
        return self.buf, self.i, min(k, self.block - self.i)

    def take(self, k: int) -> None:
        """Mark k rows of `rows` as used."""
        if not 0 <= k <= self.block - self.i:
            raise ValueError(f"cannot take {k} rows: {self.block - self.i} left in the block")
        self.i += k
