"""Read auvsim HDF5 datasets (docs/FORMAT.md); windows for estimators are cut by auvsim.data.windows.

ds = open_dataset("data/quick.h5")
ds.trajectories(split="train")            # ids
tr = ds.load("000003")                    # {group: {name: array}}

"""

from __future__ import annotations

import json
from pathlib import Path

import h5py

from auvsim.data.schema import FORMAT_NAME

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
    def settings(self):
        """The generation configuration typed (data.config.DatasetConfig); None for an imported
        recording, which has none."""
        from auvsim.data.config import DatasetConfig

        return DatasetConfig.from_stored(self.config) if "dataset" in self.config else None

    @property
    def has_labels(self) -> bool:
        """False for a file of DVL data only (imported without a reference navigation)."""
        return self.file.attrs.get("labels", "vdot_b,a_inertial_b") != "none"

    def require_labels(self, label: str) -> None:
        """Refuse, by name, a label from a file that has none."""
        if not self.has_labels:
            raise DatasetError(
                f"{self.path}: holds DVL data only (imported without a reference navigation), so "
                f"it has no label {label!r}; re-import with --reference NAV.csv --mapping MAP.toml"
            )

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
            raise DatasetError(
                f"{self.path}: trajectory {tid} attributes cannot be read — corrupted? ({exc})"
            ) from None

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


def to_xarray(path, trajectory: str | None = None, group: str | None = "dvl"):
    """The file in xarray: with no trajectory, the whole file as a DataTree (trajectories/ID/GROUP
    nodes, each with `time_s` and its labelled component axes as coordinates); with one, that
    trajectory's group as a Dataset (group=None: {group: Dataset}), read into memory. CF attributes
    kept. Needs xarray and h5netcdf (`pip install auvsim[xarray]`); the same as xarray.open_datatree /
    open_dataset(path, ..., engine="h5netcdf", phony_dims="sort")."""
    try:
        import xarray as xr
    except ModuleNotFoundError:
        raise DatasetError("to_xarray needs xarray and h5netcdf: pip install 'auvsim[xarray]'") from None
    with open_dataset(path) as ds:
        if trajectory is None:
            pass
        elif group is not None and group not in ds._group(trajectory):
            raise DatasetError(
                f"{path}: trajectory {trajectory} has no group {group!r} (has {sorted(ds._group(trajectory))})"
            )
        groups = (
            [k for k, v in ds._group(trajectory).items() if isinstance(v, h5py.Group)]
            if trajectory is not None and group is None
            else [group]
        )
    opts = {"engine": "h5netcdf", "phony_dims": "sort", "decode_timedelta": False}
    if trajectory is None:
        with xr.open_datatree(path, **opts) as tree:
            return tree.load()
    out = {}
    for g in groups:
        with xr.open_dataset(path, group=f"trajectories/{trajectory}/{g}", **opts) as x:
            out[g] = x.load()
    return out if group is None else out[group]
