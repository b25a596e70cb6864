"""Files with many trajectories: the shared /axisN dimension scales must take any number of arrays.

In HDF5's oldest file format (h5py's default) a scale lists its attached arrays in one 64 kB object
header, which the shared /axis3 scale filled after about 4,000 arrays (some 160 trajectories); a
larger dataset then failed at the end of its generation. Files are written in the 1.10 format
(auvsim.data.schema.LIBVER)."""

import h5py
import numpy as np

from auvsim.data.schema import attach_time_scale, open_for_writing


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
