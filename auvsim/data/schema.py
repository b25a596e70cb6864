"""The auvsim HDF5 dataset format (docs/FORMAT.md): its name and version, the root attributes and the
per-field attributes every writer stores. Shared by the generator (auvsim.data.generate), the importers
and the reader (auvsim.data.reader); importing it does not import the simulator."""

import datetime
import json

import numpy as np

from auvsim import __version__

FORMAT_NAME = "auvsim-dataset"
#: bumped whenever stored bytes change meaning (2: one random stream per purpose, signed DVL latency;
#: 3: CF units strings and long_name, time_s as a dimension scale of each group, labels root attribute;
#: 4: the HDF5 1.8 file format, LIBVER; 5: gzip chunks of whole rows deflated by ISA-L, data/chunks.py;
#: 6: the axisN scales in each trajectory's group instead of the file's root; 7: ISA-L's streaming
#: encoder, which runs without the GIL: some chunks' deflated bytes differ, the arrays do not;
#: 8: each trajectory group copied whole from a template, its scales attached after (ScaleLinks): the
#: same arrays, attributes and scales, laid out otherwise in the file; 9: component axes labelled by
#: coordinate variables (ned, frd, rpy, wxyz, beam, actuator) instead of axisN indices, time stamps
#: on the simulation grid (k / rate, not the simulation clock's sum of steps: at most 1.4e-11 s apart
#: over 100 s, every other array as in 8: benchmarks/compare_arrays.py), CF standard_name, flags, Conventions)
FORMAT_VERSION = 10
#: the CF version whose attributes the files carry (root attribute Conventions)
CONVENTIONS = "CF-1.10"

#: HDF5 file-format bounds of every file written: 1.8 (2008) and newer. In the oldest format, the
#: default, a dimension scale keeps the list of arrays attached to it in one 64 kB object header,
#: which the shared /axisN scales fill after about 4,000 arrays (some 160 trajectories): a larger
#: dataset failed at the end of its generation. The 1.8 format stores large attribute lists densely.
#: Not 1.10: its superblock marks a file open for writing, so a .partial left by a killed run could
#: not be reopened to resume (nor read while being written) without h5clear.
LIBVER = ("v108", "latest")


def open_for_writing(path, mode: str = "w"):
    """h5py.File for writing a dataset (mode "w", or "a" to resume), in the LIBVER format."""
    import h5py

    return h5py.File(path, mode, libver=LIBVER)


#: auvsim unit strings -> CF/UDUNITS strings stored in the `units` attribute (v3)
CF_UNITS = {
    "m/s": "m s-1",
    "m/s^2": "m s-2",
    "rad/s": "rad s-1",
    "rad/s^2": "rad s-2",
    "-": "1",
    "deg": "degree",
    "counts": "1",
    "%": "percent",
}


#: CF standard names of the stored fields that have one (CF standard name table)
STANDARD_NAMES = {
    "time_s": "time",
    "depth_m": "depth",
    "true_depth_m": "depth",
    "altitude_m": "height_above_sea_floor",
}
#: CF flag variables: name -> (flag_values, flag_meanings)
FLAGS = {
    "bottom_lock": ([0, 1], "no_bottom_lock bottom_lock"),
    "beam_valid": ([0, 1], "invalid valid"),
}


def annotate_dataset(d, unit: str, frame: str, description: str) -> None:
    """CF-style attributes of one stored array: `units` parseable by UDUNITS (a column list such as
    'rad, rad, rpm' goes to `units_per_column` with units '1'), `long_name`, `standard_name` where CF
    has one (STANDARD_NAMES), `flag_values`/`flag_meanings` for the validity flags (FLAGS), and
    auvsim's `frame`."""
    name = d.name.rsplit("/", 1)[-1]
    if "," in unit:
        d.attrs["units"], d.attrs["units_per_column"] = "1", unit
    else:
        d.attrs["units"] = CF_UNITS.get(unit, unit)
    d.attrs["long_name"] = description or name
    d.attrs["frame"] = frame
    d.attrs["description"] = description
    if name in STANDARD_NAMES:
        d.attrs["standard_name"] = STANDARD_NAMES[name]
        if STANDARD_NAMES[name] == "depth":
            d.attrs["positive"] = "down"
        if name == "time_s":
            d.attrs["axis"] = "T"
    if name in FLAGS:
        values, meanings = FLAGS[name]
        d.attrs["flag_values"] = np.array(values, np.uint8)
        d.attrs["flag_meanings"] = meanings


#: labelled component axes: scale name -> labels (a coordinate variable of that name in each trajectory)
COMPONENTS = {
    "ned": ("north", "east", "down"),
    "frd": ("forward", "starboard", "down"),
    "rpy": ("roll", "pitch", "yaw"),
    "wxyz": ("w", "x", "y", "z"),
    "beam": ("1", "2", "3", "4"),
    "actuator": ("rudder", "stern_planes", "propeller"),
}


def component_axis(name: str, width: int, frame: str) -> str:
    """The scale that labels the second axis of a [K, width] array, from its name and frame: ned, frd,
    rpy, wxyz, beam, actuator (COMPONENTS), else axisN (component index)."""
    if name == "q_nb" and width == 4:
        return "wxyz"
    if name == "euler_rad" and width == 3:
        return "rpy"
    if name in ("actuators", "commands") and width == 3:
        return "actuator"
    if frame == "beam" and width == 4:
        return "beam"
    if width == 3 and frame.startswith("NED"):
        return "ned"
    if width == 3 and ("FRD" in frame or frame == "DVL"):
        return "frd"
    return f"axis{width}"


def _axis_scale(home, key: str, n: int):
    """The scale `key` (COMPONENTS' labels, or axisN: the component index 0 … N−1) in group `home` for
    the second axis of [K, N] arrays of its subgroups (a trajectory's own: a scale shared by the whole
    file lists every array attached to it, and each attachment rewrites that list, so a file's writing
    time grew with the square of its size)."""
    import h5py

    if key not in home:
        if key in COMPONENTS:
            d = home.create_dataset(key, data=np.array(COMPONENTS[key], dtype=object), dtype=h5py.string_dtype())
            d.attrs["long_name"] = f"component: {', '.join(COMPONENTS[key])}"
        else:
            d = home.create_dataset(key, data=np.arange(n, dtype=np.int32))
            d.attrs["long_name"] = f"component index of {n}-wide arrays (their `frame` attribute names the axes)"
        d.attrs["units"], d.attrs["frame"], d.attrs["description"] = "1", "-", d.attrs["long_name"]
        d.make_scale(key)
    return home[key]


def attach_time_scale(group) -> None:
    """Make the group's `time_s` an HDF5 dimension scale and attach it to the first axis of every
    array of the same length, and the component scales of its parent group (the trajectory:
    component_axis) to their other axes, so that xarray (engine h5netcdf) sees a real time coordinate
    and labelled components (h5netcdf refuses labelled and unlabelled axes mixed). The importers'
    entry; the generator, which knows the shapes, calls attach_scales_low directly."""
    frames = {name: str(d.attrs.get("frame", "-")) for name, d in group.items() if hasattr(d, "shape")}
    attach_scales_low(
        group.id, {name: d.shape for name, d in group.items() if hasattr(d, "shape")}, group.parent, frames
    )


def attach_scales_low(group_id, shapes: dict, home, frames: dict | None = None) -> None:
    """attach_time_scale through HDF5's low-level calls (H5DSset_scale, H5DSattach_scale; no
    high-level objects): group_id an h5py GroupID, shapes {array name: shape} of its arrays, home its
    parent group (where the component scales are), frames {array name: frame attribute}."""
    import h5py

    if "time_s" not in shapes or len(shapes["time_s"]) != 1:
        return
    t = h5py.h5d.open(group_id, b"time_s")
    h5py.h5ds.set_scale(t, b"time_s")
    k = shapes["time_s"][0]
    axes = {}  # scale name -> its id
    for name in sorted(shapes):  # HDF5's link order, as group.items() gives it
        shape = shapes[name]
        if name == "time_s" or len(shape) < 1 or shape[0] != k:
            continue
        d = h5py.h5d.open(group_id, name.encode())
        h5py.h5ds.attach_scale(d, t, 0)
        for ax in range(1, len(shape)):
            n = shape[ax]
            key = component_axis(name, n, (frames or {}).get(name, "-")) if ax == 1 else f"axis{n}"
            if key not in axes:
                axes[key] = _axis_scale(home, key, n).id
            h5py.h5ds.attach_scale(d, axes[key], ax)


class ScaleLinks:
    """The dimension-scale references of a group tree whose scales H5DS attached (attach_scales_low),
    as paths relative to its root, for a copy of the tree without them (H5Ocopy would keep each
    reference's target, the source's object): write(copy) gives every array its DIMENSION_LIST and
    every scale its REFERENCE_LIST whole, in H5DS's order and types, one attribute per object, where
    H5DSattach_scale reads and rewrites the scale's list at every attachment."""

    def __init__(self, root):
        import h5py

        self.dimension_lists, self.reference_lists = [], []
        f, cut = root.file, len(root.name.rstrip("/")) + 1

        def path(ref) -> bytes:
            return f[ref].name[cut:].encode()

        def visit(name, obj):
            if not isinstance(obj, h5py.Dataset):
                return
            if "DIMENSION_LIST" in obj.attrs:
                dims = [[path(r) for r in dim] for dim in obj.attrs["DIMENSION_LIST"]]
                self.dimension_lists.append((name.encode(), dims, obj.attrs.get_id("DIMENSION_LIST").get_type()))
            if "REFERENCE_LIST" in obj.attrs:
                a = obj.attrs.get_id("REFERENCE_LIST")
                entries = [(path(r), int(k)) for r, k in obj.attrs["REFERENCE_LIST"]]
                self.reference_lists.append((name.encode(), entries, a.get_type(), a.dtype))

        root.visititems(visit)
        self.objects = sorted({e[0] for e in self.dimension_lists} | {e[0] for e in self.reference_lists})

    def remove_from(self, root) -> None:
        """Delete the lists from the tree they were read from (a template to be copied)."""
        import h5py

        for p, *_ in self.dimension_lists:
            h5py.h5a.delete(h5py.h5o.open(root.id, p), b"DIMENSION_LIST")
        for p, *_ in self.reference_lists:
            h5py.h5a.delete(h5py.h5o.open(root.id, p), b"REFERENCE_LIST")

    def write(self, group_id) -> None:
        """Attach the scales of the copy at group_id (an h5py GroupID) to its own arrays."""
        import h5py

        ref = {p: h5py.h5r.create(group_id, p, h5py.h5r.OBJECT) for p in self.objects}
        for p, dims, tid in self.dimension_lists:
            value = np.empty(len(dims), dtype=object)
            for i, dim in enumerate(dims):
                value[i] = np.array([ref[q] for q in dim], dtype=h5py.ref_dtype)
            space = h5py.h5s.create_simple((len(dims),))
            h5py.h5a.create(h5py.h5o.open(group_id, p), b"DIMENSION_LIST", tid, space).write(value)
        for p, entries, tid, dtype in self.reference_lists:
            value = np.array([(ref[q], k) for q, k in entries], dtype=dtype)
            space = h5py.h5s.create_simple((len(entries),))
            h5py.h5a.create(h5py.h5o.open(group_id, p), b"REFERENCE_LIST", tid, space).write(value)


def write_root_attributes(f, config_json: str, seed, splits: dict, labels: str) -> None:
    """The root attributes of a dataset file being written (`complete` stays False until the writer
    sets it at the end): format name and version, package version, configuration (JSON), seed,
    creation time (UTC), {trajectory id: split} and the labels it holds ("none" for DVL data only)."""
    f.attrs["format"] = FORMAT_NAME
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["Conventions"] = CONVENTIONS
    f.attrs["auvsim_version"] = __version__
    f.attrs["config"] = config_json
    f.attrs["seed"] = seed
    f.attrs["created"] = datetime.datetime.now(datetime.timezone.utc).isoformat()
    f.attrs["complete"] = False
    f.attrs["splits"] = json.dumps(splits)
    f.attrs["labels"] = labels


def field_docs() -> dict:
    """{group: {field: (unit, frame, description)}} for every field the generator stores, taken from
    the modules that make them (truth, DVL, IMU, depth sensor)."""
    from auvsim.dynamics.truth import FIELDS as TRUTH_FIELDS
    from auvsim.sensors.fields import DEPTH_FIELDS, IMU_FIELDS, RECORD_FIELDS

    return {
        "truth": {
            "time_s": ("s", "-", "simulation time"),
            **{k: (u, fr, d) for k, (_s, u, fr, d) in TRUTH_FIELDS.items()},
        },
        "dvl": RECORD_FIELDS,
        "imu": IMU_FIELDS,
        "depth": DEPTH_FIELDS,
    }
