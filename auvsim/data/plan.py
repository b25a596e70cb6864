"""A generation plan checked before anything runs: the output path, the disk space and the memory it needs.

Each check raises ConfigError naming the problem, the numbers and what to change.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import TYPE_CHECKING

from auvsim import memory
from auvsim.data.errors import ConfigError

if TYPE_CHECKING:
    from auvsim.data.config import DatasetConfig

#: rough size of the stored data per truth sample (measured: the paper preset stores about
#: 28 kB per simulated second at 100 Hz truth rate, IMU and sensors included)
BYTES_PER_TRUTH_SAMPLE = 300


def planned_bytes(cfg: DatasetConfig) -> int:
    ds = cfg.dataset
    return int(ds.trajectories * ds.duration_s * ds.truth_rate_hz * BYTES_PER_TRUTH_SAMPLE)


def check_output_path(out: Path, overwrite: bool) -> None:
    """Refuse an output path that cannot be written, before anything is simulated."""
    if out.is_dir():
        raise ConfigError(f"--out {out}: is a directory; give a file name such as {out / 'data.h5'}")
    if out.exists() and not overwrite:
        raise ConfigError(f"{out} exists; pass --overwrite to replace it")
    parent = _existing_ancestor(out)
    if not parent.is_dir():
        raise ConfigError(f"--out {out}: {parent} is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f"--out {out}: the directory {parent} is not writable")


def _existing_ancestor(path: Path) -> Path:
    """The nearest folder above `path` that exists (where it will be created)."""
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    return parent


def check_disk_space(cfg: DatasetConfig, out: Path) -> None:
    parent = _existing_ancestor(out)
    need, free = planned_bytes(cfg), shutil.disk_usage(parent).free
    if need > free:
        ds = cfg.dataset
        raise ConfigError(
            f"dataset.trajectories: {ds.trajectories} x {ds.duration_s:g} s needs about "
            f"{need / 1e9:.1f} GB, but {parent} has {free / 1e9:.1f} GB free"
        )


def check_memory(cfg: DatasetConfig, workers: int) -> None:
    """Refuse, before anything runs, a batch size whose batches in flight do not fit the memory: each
    worker (or this process) holds up to two batches (one simulated while the last is written)."""
    ds = cfg.dataset
    n = min(ds.batch_size, ds.trajectories)
    need = 2 * max(workers, 1) * memory.simulation_bytes(n, ds.duration_s, ds.truth_rate_hz)
    try:
        memory.check(
            need,
            f"dataset.batch_size: {max(workers, 1)} worker(s) x 2 batches of {n} vehicles x {ds.duration_s:g} s "
            f"at {ds.truth_rate_hz:g} Hz",
            "lower dataset.batch_size (--set dataset.batch_size=N) or --workers",
        )
    except memory.MemoryPlanError as exc:
        raise ConfigError(str(exc)) from None
