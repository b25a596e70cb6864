"""Identity of the auvsim HDF5 dataset format (docs/FORMAT.md), shared by the writers
(datagen, seadata) and the reader (dataset) without importing the simulator."""

import numpy as np

FORMAT_NAME = "auvsim-dataset"
#: bumped whenever stored bytes change meaning (2: one random stream per purpose, signed DVL latency;
#: 3: CF units strings and long_name, time_s as a dimension scale of each group, labels root attribute)
FORMAT_VERSION = 3

#: auvsim unit strings -> CF/UDUNITS strings stored in the `units` attribute (v3)
CF_UNITS = {"m/s": "m s-1", "m/s^2": "m s-2", "rad/s": "rad s-1", "rad/s^2": "rad s-2", "-": "1", "deg": "degree",
            "counts": "1", "%": "percent"}


def annotate_dataset(d, unit: str, frame: str, description: str) -> None:
    """CF-style attributes of one stored array: `units` parseable by UDUNITS (a column list such as
    'rad, rad, rpm' goes to `units_per_column` with units '1'), `long_name`, and auvsim's `frame`."""
    if "," in unit:
        d.attrs["units"], d.attrs["units_per_column"] = "1", unit
    else:
        d.attrs["units"] = CF_UNITS.get(unit, unit)
    d.attrs["long_name"] = description or d.name.rsplit("/", 1)[-1]
    d.attrs["frame"] = frame
    d.attrs["description"] = description


def _axis_scale(root, n: int):
    """The file's shared scale /axisN (component index 0 … N−1) for the second axis of [K, N] arrays."""
    name = f"axis{n}"
    if name not in root:
        d = root.create_dataset(name, data=np.arange(n, dtype=np.int32))
        d.attrs["long_name"] = f"component index of {n}-wide arrays (their `frame` attribute names the axes)"
        d.attrs["units"], d.attrs["frame"], d.attrs["description"] = "1", "-", d.attrs["long_name"]
        d.make_scale(name)
    return root[name]


def attach_time_scale(group) -> None:
    """Make the group's `time_s` an HDF5 dimension scale and attach it to the first axis of every
    array of the same length, and the file's /axisN scales to their second axis, so that xarray
    (engine h5netcdf) sees a real time coordinate (h5netcdf refuses labelled and unlabelled axes mixed)."""
    t = group.get("time_s")
    if t is None or t.ndim != 1:
        return
    t.make_scale("time_s")
    root = group.file
    for name, d in group.items():
        if name != "time_s" and d.ndim >= 1 and d.shape[0] == t.shape[0]:
            d.dims[0].attach_scale(t)
            for ax in range(1, d.ndim):
                d.dims[ax].attach_scale(_axis_scale(root, d.shape[ax]))
