"""Training data: windows from a dataset split, validation carving and the paper's augmentation.

Windows come from auvsim.data.windows (DVL velocities in body FRD, m/s; labels in
body FRD, m/s²). When a dataset has no validation split (the sea data), the
last `val_fraction` of every training trajectory's windows in time becomes
the validation set, so that validation windows never overlap training ones.

Augmentation (paper, §4): extra noisy copies of each training segment, with
v' = (1 + s)·v + b + n per axis, s ~ N(0, scale_sigma) and b ~ N(0,
bias_sigma_mps) drawn once per copy, n ~ N(0, noise_sigma_mps) per sample;
labels unchanged. The paper adds ten noisy segments to its ten (one copy per
segment, doubling the set): copies = 1 by default. Defaults: scale_sigma
0.01, bias_sigma_mps 0.01 m/s, noise_sigma_mps 0.02 m/s.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from auvsim import memory
from auvsim.data.labels import DEFAULT_LABEL_SOURCE
from auvsim.data.reader import Dataset
from auvsim.data.windows import Windows, load_windows, trajectory_windows


@dataclasses.dataclass(frozen=True)
class Augmentation:
    copies: int = 1
    scale_sigma: float = 0.01
    bias_sigma_mps: float = 0.01
    noise_sigma_mps: float = 0.02


def drop_samples(split: Windows, p: float, seed: int = 0) -> Windows:
    """A copy of `split` with each DVL sample of each window marked invalid with probability p
    (i.i.d., seeded): training data for a mask-channel model. Labels are unchanged."""
    if not 0.0 <= p < 1.0:
        raise ValueError(f"sample dropout must be in [0, 1), got {p}")
    rng = np.random.default_rng(seed)
    valid = split.valid & (rng.random(split.valid.shape) >= p)
    return dataclasses.replace(split, valid=valid)


def check_memory(ds: Dataset, window: int, trajectories=None, copies: int = 0) -> None:
    """Refuse, before any window is cut, a training set whose windows do not fit the memory: each
    window holds window x (3 velocities + a stamp, float64, + a flag) and a label, twice over while
    the parts are joined, plus its float32 network input."""
    tids = ds.trajectories("train") if trajectories is None else list(trajectories)
    have = set(ds.trajectories())
    pings = sum(int(ds.file[f"trajectories/{t}/dvl/time_s"].shape[0]) for t in tids if t in have)
    windows = pings * (1 + max(copies, 0))
    per = 2 * (window * (3 * 8 + 8 + 1) + 3 * 8 + 16) + window * 3 * 4
    memory.check(
        windows * per,
        f"training on {windows:,} windows of {window} samples ({len(tids)} trajectories x {1 + copies} copies)",
        "train on fewer trajectories (--trajectories) or fewer --augment copies",
    )


def train_val(
    ds: Dataset,
    window: int,
    label: str,
    trajectories: list[str] | None = None,
    val_fraction: float = 0.2,
    augmentation: Augmentation | None = None,
    seed: int = 0,
    invalid: str = "drop",
    label_source: str = DEFAULT_LABEL_SOURCE,
):
    """(train Windows, val Windows): the dataset's val split if it has one, else the last
    val_fraction of each training trajectory; augmentation copies are added to train only."""
    tids = ds.trajectories("train") if trajectories is None else list(trajectories)
    check_memory(ds, window, tids, augmentation.copies if augmentation is not None else 0)
    has_val = len(ds.trajectories("val")) > 0 and trajectories is None
    rng = np.random.default_rng(seed)
    train_parts, val_parts = [], []
    for tid in tids:
        w = trajectory_windows(ds, tid, window, label, invalid, label_source=label_source)
        if has_val:
            train_parts.append(w)
        else:
            cut = np.quantile(w.ping, 1 - val_fraction) if len(w) else 0
            train_parts.append(w.subset(w.ping < cut - window + 1))  # no ping shared with val
            val_parts.append(w.subset(w.ping >= cut))
        if augmentation is not None and augmentation.copies > 0:
            d = ds.load(tid, groups=("dvl",))["dvl"]
            v = d["velocity_body_mps"]
            for _ in range(augmentation.copies):
                s = rng.normal(0, augmentation.scale_sigma, 3)
                b = rng.normal(0, augmentation.bias_sigma_mps, 3)
                noisy = (1 + s) * v + b + rng.normal(0, augmentation.noise_sigma_mps, v.shape)
                a = trajectory_windows(ds, tid, window, label, invalid, v_body=noisy, label_source=label_source)
                if not has_val:
                    a = a.subset(a.ping < cut - window + 1)
                train_parts.append(a)
    val = (
        load_windows(ds, "val", window, label, invalid=invalid, label_source=label_source)
        if has_val
        else Windows.concat(val_parts)
    )
    return Windows.concat(train_parts), val
