"""Datasets that open in standard tools: CF attributes, a time coordinate in xarray, the seabed rebuilt."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from auvsim.data import generate as datagen
from auvsim.data.config import load_preset
from auvsim.data.reader import open_dataset, to_xarray
from auvsim.environment.seabed import seabed_of_dataset

xr = pytest.importorskip("xarray", reason="xarray not installed (pip install 'auvsim[xarray]')")
pytest.importorskip("h5netcdf", reason="h5netcdf not installed (pip install 'auvsim[xarray]')")


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    cfg = load_preset("quick")
    cfg["dataset"].update({"trajectories": 2, "duration_s": 20.0, "batch_size": 2})
    cfg["seabed"].update({"kind": "rough", "roughness_m": 2.0})
    p = tmp_path_factory.mktemp("std") / "small.h5"
    datagen.generate(cfg, p, progress=False)
    return p


def test_every_group_has_a_time_coordinate_in_xarray(small):
    with open_dataset(small) as ds:
        tid = ds.trajectories()[0]
        arrays = ds.load(tid)
    for group, data in arrays.items():
        x = xr.open_dataset(small, group=f"trajectories/{tid}/{group}", engine="h5netcdf", phony_dims="sort")
        assert "time_s" in x.coords and x.sizes["time_s"] == len(data["time_s"]), group
        assert not any(d.startswith("phony_dim") for d in x.dims), (group, x.dims)
        for name, v in data.items():
            if name != "time_s":
                assert x[name].dims[0] == "time_s", (group, name)
                assert np.array_equal(x[name].values, v, equal_nan=True), (group, name)
        mine = to_xarray(small, tid, group)
        assert mine.identical(x.load()), group
        x.close()


def test_units_are_cf_strings(small):
    seen = set()
    with h5py.File(small) as f:

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and name.startswith("trajectories"):
                seen.add(obj.attrs["units"])
                assert obj.attrs["long_name"], name

        f.visititems(visit)
    allowed = {"1", "m", "s", "rad", "m s-1", "m s-2", "rad s-1", "rad s-2"}
    assert seen <= allowed, seen - allowed
    assert {"m s-1", "m s-2", "rad s-1"} <= seen


def test_seabed_rebuilt_from_the_dataset_gives_the_stored_altitudes(small):
    with open_dataset(small) as ds:
        sb = seabed_of_dataset(ds)
        assert sb.config.kind == "rough"
        for tid in ds.trajectories():
            tr = ds.load(tid, groups=("truth",))["truth"]
            alt = sb.altitude(tr["pos_ned_m"])
            assert np.isfinite(alt).all()
            assert np.abs(alt - tr["altitude_m"]).max() < 1e-9
            assert np.ptp(tr["altitude_m"]) > 0.1  # a rough seabed: altitude varies along the track
