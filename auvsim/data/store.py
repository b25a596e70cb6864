"""How a trajectory is stored in a dataset file: its group copied from an in-memory template,
its arrays compressed (gzip by ISA-L, auvsim/data/chunks.py; lzf; none) and written, its `complete`
attribute last. Every way of generating writes through these (auvsim/data/writers.py); the format
is docs/FORMAT.md."""

from __future__ import annotations

import dataclasses
import functools
import itertools
import json
import os
from typing import TYPE_CHECKING

import h5py
import numpy as np

from auvsim.data.schema import (
    LIBVER,
    ScaleLinks,
    annotate_dataset,
    attach_scales_low,
    attach_time_scale,
    field_docs,
)

if TYPE_CHECKING:
    from auvsim.data.config import DatasetConfig


@functools.cache
def _field_docs() -> dict:
    """The generator's field docs (schema.field_docs), read once; not at import, so that the importers,
    which store through this module, do not load the simulator's sensor models and the compiled
    chunk encoder (auvsim.data.chunks, imported where generation's arrays are written)."""
    return field_docs()


#: groups whose float arrays dataset.float32 narrows (time stamps stay float64)
FLOAT32_GROUPS = ("truth", "imu")


def write_trajectory(
    f: h5py.File, spec, groups: dict, cfg: DatasetConfig, flush: bool = True, encoded: dict | None = None
) -> int:
    """Write one trajectory group; its `complete` attribute is set last. Returns bytes stored.
    flush=False: the caller flushes the file (the writers beside the simulation, once per batch).
    encoded: its gzip arrays' chunks from encode_trajectory (the same bytes, compressed beforehand)."""
    from auvsim.data.chunks import write_chunks, write_encoded

    name = f"trajectories/{spec.index:06d}"
    if name in f:
        del f[name]
    ds = cfg.dataset
    storage = (ds.compression, ds.compression_level)
    stored = _stored_groups(groups, ds.float32, ds.dt_s)
    template = _trajectory_template(stored, *storage)
    f.copy(template.root, name)  # empty arrays with their attributes, the scales not yet attached
    g = f[name]
    template.links.write(g.id)
    g.attrs["vehicle"] = ds.vehicle
    g.attrs["mission"] = json.dumps(spec.mission, sort_keys=True)
    g.attrs["current"] = json.dumps(dataclasses.asdict(spec.current), sort_keys=True)
    g.attrs["waves"] = json.dumps(dataclasses.asdict(spec.waves), sort_keys=True)
    g.attrs["origin_ne_m"] = np.array(spec.origin_ne_m)
    g.attrs["seed"] = json.dumps({"entropy": spec.seed_entropy, "spawn_key": [spec.index]})
    g.attrs["duration_s"] = ds.duration_s
    g.attrs["split"] = spec.split
    if spec.dvl_errors:
        g.attrs["dvl_errors"] = json.dumps(spec.dvl_errors, sort_keys=True)
    nbytes = 0
    for gname, arrays in stored.items():
        sub = h5py.h5g.open(g.id, gname.encode())
        for k, v in arrays.items():
            d = h5py.h5d.open(sub, k.encode())  # low level: no Dataset object, no property-list reads
            if encoded is not None and (gname, k) in encoded:
                write_encoded(d, encoded[(gname, k)])
            elif (gname, k) in template.gzip_chunks:
                write_chunks(d, v, template.gzip_chunks[(gname, k)], storage[1])  # DEFLATE by ISA-L (chunks.py)
            elif v.size:
                d.write(h5py.h5s.ALL, h5py.h5s.ALL, np.ascontiguousarray(v))
            nbytes += d.get_storage_size()
    g.attrs["complete"] = True
    if flush:
        f.flush()
    return nbytes


def write_records(f: h5py.File, records: list, by_index: dict, cfg: DatasetConfig, encoded=None, written=None) -> None:
    """Write a batch's trajectories, records [(index, groups)] in order, into `f` (flushed by the caller
    or when it is closed); encoded: encode_ahead's list (None, or None for a trajectory: compressed as
    it is written); written(): called after each trajectory (a progress bar's update)."""
    for k, (index, groups) in enumerate(records):
        write_trajectory(f, by_index[index], groups, cfg, flush=False, encoded=encoded[k] if encoded else None)
        if written is not None:
            written()


def encode_trajectory(groups: dict, cfg: DatasetConfig) -> dict:
    """{(group, array): chunks} of a trajectory's gzip arrays, compressed as write_trajectory would
    (chunks.encode_chunks): the CPU-heavy part of writing, done before the file is touched."""
    from auvsim.data.chunks import encode_chunks

    ds = cfg.dataset
    storage = (ds.compression, ds.compression_level)
    stored = _stored_groups(groups, ds.float32, ds.dt_s)
    template = _trajectory_template(stored, *storage)
    return {(g, k): encode_chunks(stored[g][k], shape, storage[1]) for (g, k), shape in template.gzip_chunks.items()}


#: the time stamps of a trajectory's groups, stored on the simulation grid (on_grid)
TIME_FIELDS = ("time_s", "measured_at_s")


def on_grid(t: np.ndarray, dt: float) -> np.ndarray:
    """Time stamps [s] as the simulation grid's k / (1/dt) when 1/dt is a whole number of steps per
    second (k·dt otherwise): the value of the decimal time itself, so that selecting by a label such as
    10.0 finds it (the simulation's clock, a sum of steps, drifts from it: 1.4e-11 s after 100 s at 0.01 s, benchmarks/compare_arrays.py)."""
    rate = 1.0 / dt
    k = np.round(np.asarray(t, float) / dt)
    return k / round(rate) if abs(rate - round(rate)) < 1e-9 else k * dt


def _stored_groups(groups: dict, narrow: bool, dt: float) -> dict:
    """{group: {name: array as stored}}: time stamps on the simulation grid (on_grid); dataset.float32
    (narrow) narrows the other float arrays of FLOAT32_GROUPS."""
    return {
        g: {
            k: on_grid(v, dt) if k in TIME_FIELDS else _stored(v, narrow and g in FLOAT32_GROUPS)
            for k, v in arrays.items()
        }
        for g, arrays in groups.items()
    }


def _stored(v, narrow: bool) -> np.ndarray:
    """An array as stored: booleans as uint8, float64 as float32 where narrow."""
    v = np.asarray(v)
    if v.dtype == bool:
        return v.astype(np.uint8)
    if narrow and v.dtype == np.float64:
        return v.astype(np.float32)
    return v


@dataclasses.dataclass
class _Template:
    """An empty trajectory group in memory: root (its arrays with their attributes, the groups'
    time_s and the trajectory's axisN dimension scales), gzip_chunks {(group, array): chunk shape} and
    links (schema.ScaleLinks: the scales' attachments, written into each copy)."""

    file: h5py.File
    root: h5py.Group
    gzip_chunks: dict
    links: ScaleLinks


#: empty trajectory groups, one per layout, in memory (HDF5 core driver): a trajectory's group is
#: copied from one (H5Ocopy), its scales attached (ScaleLinks) and its arrays filled, faster than
#: creating its arrays and attributes and attaching each scale one by one (format 8)
_TEMPLATES: dict = {}
_TEMPLATE_IDS = itertools.count()


def _trajectory_template(stored: dict, comp: str, level: int) -> _Template:
    """The template for trajectories of these groups of stored arrays, made on first use."""
    from auvsim.data.chunks import create_gzip

    key = (comp, level, tuple((g, tuple((k, v.shape, v.dtype.str) for k, v in a.items())) for g, a in stored.items()))
    if key not in _TEMPLATES:
        if len(_TEMPLATES) >= 16:  # one per duration in practice; keep it bounded
            for t in _TEMPLATES.values():
                t.file.close()
            _TEMPLATES.clear()
        name = f"auvsim-template-{os.getpid()}-{next(_TEMPLATE_IDS)}"
        mem = h5py.File(name, "w", driver="core", backing_store=False, libver=LIBVER)
        root = mem.create_group("trajectory")
        filters = {"fletcher32": True, "shuffle": comp != "none"}
        if comp != "none":
            filters["compression"] = comp
        gzip_chunks = {}
        for gname, arrays in stored.items():
            sub = root.create_group(gname)
            for k, v in arrays.items():
                if v.size > 64 and comp == "gzip" and v.dtype.kind in "iuf":
                    d = create_gzip(sub, k, v.shape, v.dtype, level)
                    gzip_chunks[(gname, k)] = d.chunks
                elif v.size > 64:
                    d = sub.create_dataset(k, shape=v.shape, dtype=v.dtype, chunks=True, **filters)
                else:
                    d = sub.create_dataset(k, shape=v.shape, dtype=v.dtype)
                annotate_dataset(d, *_field_docs().get(gname, {}).get(k, ("-", "-", "")))
            frames = {k: _field_docs().get(gname, {}).get(k, ("-", "-", ""))[1] for k in arrays}
            attach_scales_low(sub.id, {k: v.shape for k, v in arrays.items()}, root, frames)
        links = ScaleLinks(root)
        links.remove_from(root)  # a copy's own are written after the copy
        _TEMPLATES[key] = _Template(mem, root, gzip_chunks, links)
    return _TEMPLATES[key]


#: compressed bytes encode_ahead holds per batch: a local worker's before it takes the file's lock (two
#: workers' writes collide less when the lock covers HDF5 calls only), the writer thread's last batch
ENCODE_AHEAD_BYTES = 128 * 2**20


def encode_ahead(records: list, cfg: DatasetConfig, budget: int = ENCODE_AHEAD_BYTES) -> list:
    """encode_trajectory's chunks of each of a batch's trajectories, in order, until `budget` bytes of
    them are held; None for the rest (compressed as they are written)."""
    out = []
    for _, groups in records:
        enc = encode_trajectory(groups, cfg) if budget > 0 else None
        budget -= sum(len(b) for chunks in (enc or {}).values() for _, b in chunks)
        out.append(enc)
    return out


def write_recording(
    f: h5py.File, tid: str, groups: dict, attrs: dict, extra_docs: dict | None = None, time_units: str | None = None
) -> None:
    """One recorded trajectory (an importer's: sea data, a user's log) as group trajectories/TID: the
    attributes `attrs`, then its groups {group: {name: array}} as given (gzip with shuffle and
    Fletcher-32, booleans as uint8), each field documented from the generator's field docs or
    `extra_docs` {group: {name: (unit, frame, text)}} and given its group's time scale; `complete` last.
    time_units: the time stamps' CF units where the recording has a real clock ("seconds since ...")."""
    g = f.create_group(f"trajectories/{tid}")
    for k, v in attrs.items():
        g.attrs[k] = v
    for gname, arrays in groups.items():
        sub = g.create_group(gname)
        for k, v in arrays.items():
            v = np.asarray(v)
            v = v.astype(np.uint8) if v.dtype == bool else v
            d = sub.create_dataset(k, data=v, compression="gzip", shuffle=True, fletcher32=True)
            doc = _field_docs().get(gname, {}).get(k) or (extra_docs or {}).get(gname, {}).get(k, ("-", "-", ""))
            annotate_dataset(d, *doc)
            if time_units and k == "time_s":
                d.attrs["units"] = time_units
        attach_time_scale(sub)
    g.attrs["complete"] = True
