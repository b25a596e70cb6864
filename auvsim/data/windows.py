"""DVL windows: the input of every acceleration estimator, cut from a dataset.

A window ends at DVL ping j and holds the DVL velocities (body FRD, m/s) of
pings j−N+1 … j, their time stamps (s) and validity; its label is the
acceleration at ping j (body FRD, m/s², auvsim.data.labels). Windows with an
invalid DVL sample are dropped by default (invalid="drop"); invalid="mask"
keeps them, with `valid` saying which samples to trust.

    with open_dataset("data/quick.h5") as ds:
        w = load_windows(ds, "train", window=5, label="vdot_b")   # Windows: X [M, 5, 3], y [M, 3] ...
"""

from __future__ import annotations

import dataclasses

import numpy as np

from auvsim.data.labels import DEFAULT_LABEL_SOURCE, LABEL_SOURCES, LABELS, central_difference_labels
from auvsim.data.reader import Dataset


@dataclasses.dataclass
class Windows:
    """X [M, N, 3] DVL velocities (body FRD, m/s), t [M, N] stamps (s), valid [M, N], y [M, 3] labels
    (body FRD, m/s²), tid [M] trajectory ids, ping [M] index of each window's last ping."""

    X: np.ndarray
    t: np.ndarray
    valid: np.ndarray
    y: np.ndarray
    tid: np.ndarray
    ping: np.ndarray

    def __len__(self):
        return len(self.y)

    @staticmethod
    def empty(window: int) -> "Windows":
        return Windows(
            np.zeros((0, window, 3)),
            np.zeros((0, window)),
            np.zeros((0, window), bool),
            np.zeros((0, 3)),
            np.zeros(0, object),
            np.zeros(0, int),
        )

    @staticmethod
    def concat(parts) -> "Windows":
        parts = list(parts)
        parts = [p for p in parts if len(p)] or parts[:1]
        if not parts:
            raise ValueError("no trajectories to take windows from")
        return Windows(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in dataclasses.fields(Windows)))

    def subset(self, mask) -> "Windows":
        return Windows(*(getattr(self, f.name)[mask] for f in dataclasses.fields(Windows)))


def windows_from_arrays(v_body, t, label, window: int, invalid: str = "drop", valid=None):
    """(X, T, V, Y, ping) from one trajectory's DVL arrays v_body [J, 3], t [J], label [J, 3], valid [J]
    (default: finite velocity), or None when the trajectory is shorter than one window."""
    if invalid not in ("drop", "mask"):
        raise ValueError(f"invalid must be 'drop' or 'mask', got {invalid!r}")
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    J = len(t)
    if J < window:
        return None
    ok = np.isfinite(v_body).all(axis=1) if valid is None else valid & np.isfinite(v_body).all(axis=1)
    idx = np.arange(window - 1, J)
    sl = idx[:, None] + np.arange(-window + 1, 1)[None, :]
    X, T, V, Y = v_body[sl], t[sl], ok[sl], label[idx]
    keep = np.isfinite(Y).all(axis=1)
    if invalid == "drop":
        keep &= V.all(axis=1)
    return X[keep], T[keep], V[keep], Y[keep], idx[keep]


def trajectory_windows(
    ds: Dataset,
    tid: str,
    window: int,
    label: str,
    invalid: str = "drop",
    v_body=None,
    label_source: str = DEFAULT_LABEL_SOURCE,
) -> Windows:
    """Windows of one trajectory; label_source "stored" reads the file's labels, "central_difference"
    differentiates them from the truth (auvsim.data.labels); v_body [J, 3] replaces the DVL velocities."""
    if label_source not in LABEL_SOURCES:
        raise ValueError(f"label source must be one of {LABEL_SOURCES}, got {label_source!r}")
    if label not in LABELS:
        raise ValueError(f"label must be one of {sorted(LABELS)}, got {label!r}")
    ds.require_labels(label)
    d = ds.load(tid, groups=("dvl",))["dvl"]
    v = d["velocity_body_mps"] if v_body is None else v_body
    y = (
        d[LABELS[label]]
        if label_source == "stored"
        else central_difference_labels(ds.load(tid, groups=("truth",))["truth"], label, d["time_s"], tid)
    )
    valid = d["bottom_lock"].astype(bool) if "bottom_lock" in d else None
    r = windows_from_arrays(v, d["time_s"], y, window, invalid, valid=valid)
    if r is None:
        return Windows.empty(window)
    X, T, V, Y, idx = r
    return Windows(X, T, V, Y, np.full(len(Y), tid, dtype=object), idx)


def load_windows(
    ds: Dataset,
    split: str | None,
    window: int,
    label: str,
    trajectories: list[str] | None = None,
    invalid: str = "drop",
    label_source: str = DEFAULT_LABEL_SOURCE,
) -> Windows:
    """All windows of a split (None: every trajectory) or of the trajectories named."""
    ds.require_labels(label)
    tids = ds.trajectories(split) if trajectories is None else trajectories
    parts = [trajectory_windows(ds, t, window, label, invalid, label_source=label_source) for t in tids]
    return Windows.concat(parts) if parts else Windows.empty(window)
