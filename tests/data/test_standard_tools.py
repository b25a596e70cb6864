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


def test_the_whole_file_is_a_datatree_with_labelled_components(small):
    """to_xarray(path): the file as a DataTree; components are labelled coordinates (NED, FRD axes,
    quaternion components, roll/pitch/yaw, beam numbers), so selection by label works and gives the
    stored column."""
    tree = to_xarray(small)
    with open_dataset(small) as ds:
        tid = ds.trajectories()[0]
        arrays = ds.load(tid)
    truth = tree[f"trajectories/{tid}/truth"].to_dataset()
    dvl = tree[f"trajectories/{tid}/dvl"].to_dataset()
    assert list(truth["ned"].values) == ["north", "east", "down"] and list(truth["wxyz"].values) == list("wxyz")
    assert truth["pos_ned_m"].dims == ("time_s", "ned") and truth["v_b_mps"].dims == ("time_s", "frd")
    np.testing.assert_array_equal(truth["pos_ned_m"].sel(ned="down").values, arrays["truth"]["pos_ned_m"][:, 2])
    np.testing.assert_array_equal(truth["euler_rad"].sel(rpy="yaw").values, arrays["truth"]["euler_rad"][:, 2])
    np.testing.assert_array_equal(truth["q_nb"].sel(wxyz="w").values, arrays["truth"]["q_nb"][:, 0])
    assert dvl["beam_range_m"].dims == ("time_s", "beam") and list(dvl["beam"].values) == ["1", "2", "3", "4"]
    assert set(to_xarray(small, tid, None)) == {"truth", "dvl", "imu", "depth"}


def test_time_stamps_are_the_decimal_times_so_label_selection_works(small):
    """Stamps are k / rate on the simulation grid: 10.0 s is found by label in every group (the
    simulation's own clock, a sum of 0.01 s steps, drifts from it by rounding)."""
    with open_dataset(small) as ds:
        tid = ds.trajectories()[0]
        arrays = ds.load(tid)
    for group, data in arrays.items():
        t = data["time_s"]
        assert np.array_equal(t, np.round(t * 100) / 100), group
        x = to_xarray(small, tid, group)
        assert float(x.sel(time_s=10.0)["time_s"]) == 10.0, group
    m = arrays["dvl"]["measured_at_s"]
    assert np.array_equal(m, np.round(m * 100) / 100)


def test_cf_attributes_read_by_cf_xarray(small):
    cfx = pytest.importorskip("cf_xarray", reason="cf_xarray not installed")
    assert cfx
    with h5py.File(small) as f:
        assert f.attrs["Conventions"] == "CF-1.10"
        tid = sorted(f["trajectories"])[0]
        lock = f[f"trajectories/{tid}/dvl/bottom_lock"]
        assert list(lock.attrs["flag_values"]) == [0, 1] and lock.attrs["flag_meanings"] == "no_bottom_lock bottom_lock"
    dvl = to_xarray(small, tid, "dvl")
    depth = to_xarray(small, tid, "depth")
    assert dvl.cf["time"].name == "time_s"  # found by its standard_name
    assert set(depth.cf[["depth"]].data_vars) == {"depth_m", "true_depth_m"}  # measured and true, both CF depth
    assert depth["depth_m"].attrs["positive"] == "down"
    assert dvl["bottom_lock"].cf.is_flag_variable
    locked = (dvl["bottom_lock"].cf == "bottom_lock").values
    np.testing.assert_array_equal(locked, dvl["bottom_lock"].values == 1)
