"""Training data: windows from a dataset split, validation carving and the paper's augmentation.

Windows come from auvsim.data.reader (DVL velocities in body FRD, m/s; labels in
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

from auvsim import frames
from auvsim.data.reader import LABELS, Dataset, windows_from_arrays
from auvsim.importers.snapir import differentiated_labels


@dataclasses.dataclass(frozen=True)
class Augmentation:
    copies: int = 1
    scale_sigma: float = 0.01
    bias_sigma_mps: float = 0.01
    noise_sigma_mps: float = 0.02


@dataclasses.dataclass
class Split:
    """Windows as arrays: X [M, N, 3], t [M, N], valid [M, N], y [M, 3], trajectory ids [M], ping [M]."""

    X: np.ndarray
    t: np.ndarray
    valid: np.ndarray
    y: np.ndarray
    tid: np.ndarray
    ping: np.ndarray

    def __len__(self):
        return len(self.y)

    @staticmethod
    def concat(parts):
        parts = list(parts)
        parts = [p for p in parts if len(p)] or parts[:1]
        if not parts:
            raise ValueError("no trajectories to take windows from")
        return Split(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in dataclasses.fields(Split)))

    def subset(self, mask):
        return Split(*(getattr(self, f.name)[mask] for f in dataclasses.fields(Split)))


def drop_samples(split: Split, p: float, seed: int = 0) -> Split:
    """A copy of `split` with each DVL sample of each window marked invalid with probability p
    (i.i.d., seeded): training data for a mask-channel model. Labels are unchanged."""
    if not 0.0 <= p < 1.0:
        raise ValueError(f"sample dropout must be in [0, 1), got {p}")
    rng = np.random.default_rng(seed)
    valid = split.valid & (rng.random(split.valid.shape) >= p)
    return dataclasses.replace(split, valid=valid)


LABEL_SOURCES = ("stored", "central_difference")


def central_difference_labels(ds: Dataset, tid: str, label: str, t_dvl: np.ndarray) -> np.ndarray:
    """Labels [K, 3] (m/s², body FRD) computed the way auvsim.importers.snapir computes them from a
    navigation solution (seadata.differentiated_labels), from the truth sampled at the DVL
    stamps t_dvl (s). On synthetic data this replaces the instantaneous accelerations of
    the dynamics by the 2 s central-difference average the sea labels are."""
    tr = ds.load(tid, groups=("truth",))["truth"]
    t = tr["time_s"]
    idx = np.clip(np.searchsorted(t, t_dvl), 1, len(t) - 1)
    idx = np.where(np.abs(t[idx - 1] - t_dvl) < np.abs(t[idx] - t_dvl), idx - 1, idx)
    if np.abs(t[idx] - t_dvl).max() > 1e-6:
        raise ValueError(f"{tid}: the truth has no samples at the DVL stamps (needed for central-difference labels)")
    C = frames.quat_to_rotmat(tr["q_nb"][idx])
    vdot_b, a_inertial_b = differentiated_labels(t_dvl, C, frames.apply(C, tr["v_b_mps"][idx]))
    return vdot_b if label == "vdot_b" else a_inertial_b


def trajectory_windows(ds: Dataset, tid: str, window: int, label: str, invalid: str = "drop",
                       v_body=None, label_source: str = "stored") -> Split:
    """Windows of one trajectory; label_source "stored" reads the file's labels, "central_difference"
    recomputes them as central_difference_labels does."""
    if label_source not in LABEL_SOURCES:
        raise ValueError(f"label source must be one of {LABEL_SOURCES}, got {label_source!r}")
    ds.require_labels(label)
    d = ds.load(tid, groups=("dvl",))["dvl"]
    v = d["velocity_body_mps"] if v_body is None else v_body
    y = d[LABELS[label]] if label_source == "stored" else central_difference_labels(ds, tid, label, d["time_s"])
    r = windows_from_arrays(v, d["time_s"], y, window, invalid,
                            valid=d["bottom_lock"].astype(bool))
    if r is None:
        return Split(np.zeros((0, window, 3)), np.zeros((0, window)), np.zeros((0, window), bool),
                     np.zeros((0, 3)), np.zeros(0, object), np.zeros(0, int))
    X, T, V, Y, idx = r
    return Split(X, T, V, Y, np.full(len(Y), tid, dtype=object), idx)


def load_split(ds: Dataset, split: str, window: int, label: str, trajectories: list[str] | None = None,
               invalid: str = "drop", label_source: str = "stored") -> Split:
    tids = ds.trajectories(split) if trajectories is None else trajectories
    return Split.concat([trajectory_windows(ds, t, window, label, invalid, label_source=label_source)
                         for t in tids])


def train_val(ds: Dataset, window: int, label: str, trajectories: list[str] | None = None,
              val_fraction: float = 0.2, augmentation: Augmentation | None = None, seed: int = 0,
              invalid: str = "drop", label_source: str = "stored"):
    """(train Split, val Split): the dataset's val split if it has one, else the last
    val_fraction of each training trajectory; augmentation copies are added to train only."""
    tids = ds.trajectories("train") if trajectories is None else list(trajectories)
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
    val = (load_split(ds, "val", window, label, invalid=invalid, label_source=label_source) if has_val
           else Split.concat(val_parts))
    return Split.concat(train_parts), val
