"""Files with many trajectories: the shared /axisN dimension scales must take any number of arrays.

In HDF5's oldest file format (h5py's default) a scale lists its attached arrays in one 64 kB object
header, which the shared /axis3 scale filled after about 4,000 arrays (some 160 trajectories); a
larger dataset then failed at the end of its generation. Files are written in the 1.8 format
(auvsim.data.schema.LIBVER), which also leaves a file a killed run left open reopenable (1.10 does not)."""

import subprocess
import sys

import h5py
import numpy as np

from auvsim.data.schema import attach_scales_low, attach_time_scale, open_for_writing


def test_shared_axis_scale_takes_five_thousand_arrays(tmp_path):
    path = tmp_path / "many.h5"
    with open_for_writing(path) as f:
        for g in range(200):
            grp = f.create_group(f"t{g:03d}")
            grp.create_dataset("time_s", data=np.arange(4.0))
            for k in range(25):
                grp.create_dataset(f"a{k}", data=np.zeros((4, 3)))
            attach_time_scale(grp)
    with h5py.File(path, "r") as f:
        assert f["t199/a24"].dims[1][0].name == "/axis3"
        assert len(f["axis3"].attrs["REFERENCE_LIST"]) == 200 * 25
        assert f["t000/a0"].dims[0][0].name == "/t000/time_s"


def test_low_level_attachment_is_the_high_level_one(tmp_path):
    """attach_scales_low (the generator's) attaches what attach_time_scale (the importers') does, to
    the same axes, in the same order on the shared scales."""
    shapes = {"time_s": (5,), "b": (5, 3), "a": (5, 3, 3), "c": (5,), "other": (4, 3), "q": (5, 4)}
    files = {}
    for how in ("high", "low"):
        files[how] = tmp_path / f"{how}.h5"
        with open_for_writing(files[how]) as f:
            for g in ("t0", "t1"):
                grp = f.create_group(g)
                for name, shape in shapes.items():
                    grp.create_dataset(name, shape=shape, dtype="f8")
                if how == "high":
                    attach_time_scale(grp)
                else:
                    attach_scales_low(grp.id, shapes, f)
    with h5py.File(files["high"], "r") as hi, h5py.File(files["low"], "r") as lo:
        for g in ("t0", "t1"):
            for name in shapes:
                a, b = hi[f"{g}/{name}"], lo[f"{g}/{name}"]
                assert a.is_scale == b.is_scale
                assert [[s.name for s in d.values()] for d in a.dims] == [[s.name for s in d.values()] for d in b.dims]
        assert lo["t1/a"].dims[2][0].name == "/axis3" and lo["t1/other"].dims[0].keys() == []
        for axis in ("axis3", "axis4"):
            refs = [(lo[r].name, i) for r, i in lo[axis].attrs["REFERENCE_LIST"]]
            assert refs == [(hi[r].name, i) for r, i in hi[axis].attrs["REFERENCE_LIST"]]


def test_a_file_left_open_by_a_killed_writer_reopens_for_resume(tmp_path):
    """generate --resume reopens the .partial of a run killed with -9 (mode "a"); the HDF5 1.10 format
    would refuse it as 'already open for write'."""
    path = tmp_path / "killed.h5"
    code = (
        "import os, numpy as np; from auvsim.data.schema import open_for_writing; "
        f"f = open_for_writing({str(path)!r}); f.create_dataset('x', data=np.arange(3)); f.flush(); os._exit(9)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 9
    with open_for_writing(path, "a") as f:
        assert list(f["x"][()]) == [0, 1, 2]
        f.create_dataset("y", data=np.zeros(2))
    with h5py.File(path, "r") as f:
        assert sorted(f) == ["x", "y"]
