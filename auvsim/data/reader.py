"""Read auvsim HDF5 datasets and cut them into DVL windows for acceleration estimation.

    ds = open_dataset("data/quick.h5")
    ds.trajectories(split="train")            # ids
    tr = ds.load("000003")                    # {group: {name: array}}
    w = make_windows(ds, split="train", window=5, label="vdot_b")
    torch_ds = WindowDataset(w)               # yields (X [3 or 4, N], y [3])

A window ends at DVL ping j and holds the DVL velocities (body FRD, m/s) of
pings j−N+1 … j and their time stamps; its label is the ground-truth
acceleration at ping j (body FRD, m/s²): "vdot_b" = d/dt of the body-frame
velocity, "a_inertial_b" = C_nbᵀ dv_NED/dt. Windows with invalid DVL samples
are dropped by default (invalid="drop"); invalid="mask" keeps them with NaNs
set to 0 and a fourth channel that is 1 where a sample is valid.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import h5py
import numpy as np

from auvsim.data.schema import FORMAT_NAME

LABELS = {"vdot_b": "vdot_b_mps2", "a_inertial_b": "a_inertial_b_mps2"}


#: what h5py raises on a damaged file (each is turned into a DatasetError naming the file)
_READ_ERRORS = (OSError, RuntimeError, TypeError, KeyError, AttributeError, ValueError)


class DatasetError(ValueError):
    """A dataset file that cannot be read as an auvsim dataset (missing, truncated, corrupted, incomplete)."""


class Dataset:
    """An open auvsim dataset (read-only)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.exists():
            raise DatasetError(f"{self.path}: no such file")
        try:
            self.file = h5py.File(self.path, "r")
        except OSError as exc:
            raise DatasetError(f"{self.path}: not a readable HDF5 file — truncated or corrupted? ({exc})") from None
        a = self.file.attrs
        if a.get("format") != FORMAT_NAME:
            self.file.close()
            raise DatasetError(f"{self.path}: not an auvsim dataset (format attribute {a.get('format')!r})")
        if not a.get("complete", False):
            self.file.close()
            raise DatasetError(f"{self.path}: incomplete dataset (its generation was interrupted)")
        self.config = json.loads(a["config"])
        self.format_version = int(a["format_version"])

    def close(self):
        self.file.close()

    @property
    def has_labels(self) -> bool:
        """False for a file of DVL data only (imported without a reference navigation)."""
        return self.file.attrs.get("labels", "vdot_b,a_inertial_b") != "none"

    def require_labels(self, label: str) -> None:
        """Refuse, by name, a label from a file that has none."""
        if not self.has_labels:
            raise DatasetError(f"{self.path}: holds DVL data only (imported without a reference navigation), so "
                               f"it has no label {label!r}; re-import with --reference NAV.csv --mapping MAP.toml")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def trajectories(self, split: str | None = None) -> list[str]:
        """Trajectory ids, optionally only those of one split (train, val, test)."""
        out = []
        try:
            for k, g in self.file["trajectories"].items():
                if not g.attrs.get("complete", False):
                    raise DatasetError(f"{self.path}: trajectory {k} is incomplete")
                if split is None or g.attrs["split"] == split:
                    out.append(k)
        except _READ_ERRORS as exc:
            if isinstance(exc, DatasetError):
                raise
            raise DatasetError(f"{self.path}: the trajectory index cannot be read — corrupted? ({exc})") from None
        return sorted(out)

    def _group(self, tid: str):
        try:
            return self.file[f"trajectories/{tid}"]
        except KeyError:
            raise DatasetError(f"{self.path}: no trajectory {tid!r}") from None
        except _READ_ERRORS as exc:
            raise DatasetError(f"{self.path}: trajectory {tid} cannot be read — corrupted? ({exc})") from None

    def attrs(self, tid: str) -> dict:
        try:
            return dict(self._group(tid).attrs)
        except _READ_ERRORS as exc:
            raise DatasetError(f"{self.path}: trajectory {tid} attributes cannot be read — corrupted? ({exc})") from None

    def load(self, tid: str, groups=("truth", "dvl", "imu", "depth")) -> dict:
        """All arrays of a trajectory: {group: {name: ndarray}} (absent groups skipped)."""
        g = self._group(tid)
        out = {}
        try:
            for name in groups:
                if name in g:
                    out[name] = {k: d[()] for k, d in g[name].items()}
        except _READ_ERRORS as exc:
            raise DatasetError(f"{self.path}: trajectory {tid} cannot be read — corrupted? ({exc})") from None
        return out

    def __iter__(self):
        for tid in self.trajectories():
            yield tid, self.load(tid)


def open_dataset(path: str | Path) -> Dataset:
    return Dataset(path)


@dataclasses.dataclass
class Windows:
    """Windows of DVL velocities: X [M, N, 3] (body FRD, m/s), t [M, N] stamps (s),
    valid [M, N], y [M, 3] label (body FRD, m/s²), plus where each came from."""

    X: np.ndarray
    t: np.ndarray
    valid: np.ndarray
    y: np.ndarray
    trajectory: np.ndarray
    ping: np.ndarray
    label: str
    window: int


def windows_from_arrays(v_body, t, label, window: int, invalid: str = "drop", valid=None):
    """Windows from one trajectory's DVL arrays: v_body [J, 3], t [J], label [J, 3]."""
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


def make_windows(ds: Dataset, split: str | None = "train", window: int = 5, label: str = "vdot_b",
                 invalid: str = "drop") -> Windows:
    """All windows of a split (see module doc)."""
    if label not in LABELS:
        raise ValueError(f"label must be one of {sorted(LABELS)}, got {label!r}")
    ds.require_labels(label)
    parts = []
    for tid in ds.trajectories(split):
        d = ds.load(tid, groups=("dvl",))["dvl"]
        r = windows_from_arrays(d["velocity_body_mps"], d["time_s"], d[LABELS[label]], window, invalid,
                                valid=d["bottom_lock"].astype(bool) if "bottom_lock" in d else None)
        if r is not None:
            parts.append((tid, r))
    if not parts:
        e3 = np.zeros((0, window, 3))
        return Windows(e3, np.zeros((0, window)), np.zeros((0, window), bool), np.zeros((0, 3)),
                       np.zeros(0, dtype=object), np.zeros(0, int), label, window)
    X = np.concatenate([p[1][0] for p in parts])
    return Windows(X, np.concatenate([p[1][1] for p in parts]), np.concatenate([p[1][2] for p in parts]),
                   np.concatenate([p[1][3] for p in parts]),
                   np.concatenate([np.full(len(p[1][4]), p[0], dtype=object) for p in parts]),
                   np.concatenate([p[1][4] for p in parts]), label, window)


def window_tensor(w: Windows, mask_channel: bool = False) -> np.ndarray:
    """Network input [M, C, N]: the 3 velocity channels (NaN -> 0), plus the validity mask if asked."""
    X = np.where(w.valid[..., None], w.X, 0.0).transpose(0, 2, 1)
    if mask_channel:
        X = np.concatenate([X, w.valid[:, None, :].astype(X.dtype)], axis=1)
    return X.astype(np.float32)


class WindowDataset:
    """A torch.utils.data.Dataset of (X [C, N] float32, y [3] float32) from Windows."""

    def __init__(self, w: Windows, mask_channel: bool = False):
        import torch
        self.X = torch.from_numpy(window_tensor(w, mask_channel))
        self.y = torch.from_numpy(w.y.astype(np.float32))

    def __len__(self):
        return len(self.y)

    def __getitem__(self, i):
        return self.X[i], self.y[i]


def to_xarray(path, trajectory: str, group: str | None = "dvl"):
    """One group of a trajectory as an xarray.Dataset with `time_s` as its coordinate (the file's
    dimension scale), CF attributes kept; group=None gives {group: Dataset} for every group.
    Needs xarray and h5netcdf (`pip install auvsim[xarray]`); the same as
    xarray.open_dataset(path, group=f"trajectories/{trajectory}/{group}", engine="h5netcdf",
    phony_dims="sort"), read into memory."""
    try:
        import xarray as xr
    except ModuleNotFoundError:
        raise DatasetError("to_xarray needs xarray and h5netcdf: pip install 'auvsim[xarray]'") from None
    with open_dataset(path) as ds:
        groups = list(ds._group(trajectory)) if group is None else [group]
        if group is not None and group not in ds._group(trajectory):
            raise DatasetError(f"{path}: trajectory {trajectory} has no group {group!r} "
                               f"(has {sorted(ds._group(trajectory))})")
    out = {}
    for g in groups:
        with xr.open_dataset(path, group=f"trajectories/{trajectory}/{g}", engine="h5netcdf",
                             phony_dims="sort", decode_timedelta=False) as x:
            out[g] = x.load()
    return out if group is None else out[group]
