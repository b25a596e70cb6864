"""Dataset generation: plan trajectories from a seed, simulate them in batches, write HDF5.

Every trajectory j derives all its randomness (mission, current, waves, start point,
sensor noise) from SeedSequence(seed, spawn_key=(j, …)), and vehicles in a
batch never interact, so the arrays do not depend on the batch size, the
number of workers or the backend. The seabed is one per dataset (seeded by
the dataset seed); trajectories start at different places on it.

Output is written to FILE.partial and renamed to FILE only when complete;
each trajectory group gets its `complete` attribute last, so `resume` keeps
finished trajectories and drops a half-written one. The format is described
in docs/FORMAT.md. With local workers (workers > 1), each worker finishes, compresses
and writes its batch into FILE.partial itself, one worker at a time (a lock they share),
so everything but the file's root scales with the workers. With one worker, a batch is
finished and written while the next is simulated, by a child forked after each batch
(`writer` "fork", the default where this process may fork), a thread, or a thread
feeding a writer process through a pipe. Storage options:
dataset.compression (gzip level dataset.compression_level, its chunks deflated by
ISA-L, auvsim/data/chunks.py; lzf; none) and dataset.float32 (docs/benchmarks.md
measures them).
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import json
import os
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np

from auvsim import console
from auvsim.data.chunks import create_gzip, encode_chunks, write_chunks, write_encoded
from auvsim.data.config import (
    ConfigError,
    depth_config,
    draw_dvl_errors,
    dvl_config,
    dvl_error_ranges,
    imu_config,
    latency_grid_range,
    seabed_config,
    to_json,
    validate_config,
)
from auvsim.data.plan import check_disk_space, check_memory, check_output_path
from auvsim.data.resume import keep_verified, stamp_partial
from auvsim.data.schema import (
    LIBVER,
    ScaleLinks,
    annotate_dataset,
    attach_scales_low,
    field_docs,
    open_for_writing,
    write_root_attributes,
)
from auvsim.dynamics.simulate import run
from auvsim.dynamics.world import SimulationDiverged, World
from auvsim.environment.current import CurrentConfig
from auvsim.environment.seabed import Seabed
from auvsim.environment.waves import WaveConfig
from auvsim.guidance.fleet import MissionController
from auvsim.guidance.maneuvers import random_mission
from auvsim.rng import PLAN_STREAMS, SPLIT_STREAM
from auvsim.sensors.common import SensorConfigError
from auvsim.sensors.dvl import DVL
from auvsim.sensors.imu import IMU, DepthSensor


@dataclasses.dataclass(frozen=True)
class TrajectorySpec:
    """Everything that defines trajectory `index` (picklable, derived from the dataset seed)."""

    index: int
    split: str
    mission: dict
    current: CurrentConfig
    origin_ne_m: tuple
    seed_entropy: int
    waves: WaveConfig = WaveConfig()
    dvl_errors: dict = dataclasses.field(default_factory=dict)  # drawn DVL error terms (config ranges)


def _ss(seed: int, *key: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(seed, spawn_key=key)


def assign_splits(n: int, fractions: dict, seed: int) -> list[str]:
    """Split labels for n trajectories: a seeded permutation cut by the fractions."""
    order = np.random.default_rng(_ss(seed, SPLIT_STREAM)).permutation(n)
    n_train = int(round(n * fractions["train"]))
    n_val = int(round(n * fractions["val"]))
    labels = np.empty(n, dtype=object)
    labels[order[:n_train]] = "train"
    labels[order[n_train : n_train + n_val]] = "val"
    labels[order[n_train + n_val :]] = "test"
    return list(labels)


def plan(cfg: dict) -> list[TrajectorySpec]:
    """The trajectories of a validated configuration, in index order."""
    ds, ms, cur, wv = cfg["dataset"], cfg["mission"], cfg["current"], cfg["waves"]
    seed = ds["seed"]
    splits = assign_splits(ds["trajectories"], ds["split"], seed)
    ranges = dvl_error_ranges(cfg)
    half = cfg["seabed"]["size_m"] / 2
    reach = ms["speed_mps"][1] * ds["duration_s"] + 50.0
    box = max(0.0, half - reach)
    specs = []
    for j in range(ds["trajectories"]):
        rng = np.random.default_rng(_ss(seed, j, PLAN_STREAMS["mission"]))
        mission_seed = int(rng.integers(2**31))  # drawn either way: the streams below do not depend on it
        if "missions" in ms:
            mission = ms["missions"][j % len(ms["missions"])]
        else:
            mission = random_mission(
                mission_seed,
                ds["duration_s"],
                speed_range=tuple(ms["speed_mps"]),
                depth_range=tuple(ms["depth_m"]),
                kinds=tuple(ms["maneuvers"]),
                segment_s=tuple(ms["segment_s"]),
            )
        current = CurrentConfig(
            speed_mps=float(rng.uniform(*cur["speed_mps"])),
            direction_deg=float(rng.uniform(0, 360)),
            sigma_mps=cur["sigma_mps"],
            tau_s=cur["tau_s"],
        )
        origin = tuple(float(x) for x in rng.uniform(-box, box, 2))
        wrng = np.random.default_rng(
            _ss(seed, j, PLAN_STREAMS["wave_config"])
        )  # own stream: calm presets keep their draws
        waves = WaveConfig(
            significant_height_m=float(wrng.uniform(*wv["significant_height_m"])),
            peak_period_s=float(wrng.uniform(*wv["peak_period_s"])),
            direction_deg=float(wrng.uniform(0, 360)),
            spread_deg=wv["spread_deg"],
            components=wv["components"],
        )
        erng = np.random.default_rng(_ss(seed, j, PLAN_STREAMS["dvl_errors"]))
        errors = draw_dvl_errors(ranges, erng, ds["dt_s"])
        specs.append(TrajectorySpec(j, splits[j], mission, current, origin, seed, waves, errors))
    return specs


def simulate_batch(cfg: dict, specs: list[TrajectorySpec]) -> list[tuple[int, dict]]:
    """Simulate trajectories together in one world; returns (index, {group: {name: array}})."""
    return finish_batch(run_batch(cfg, specs))


@dataclasses.dataclass
class RanBatch:
    """A simulated batch before its records are computed: the ground-truth recorder and the sensors
    hold their raw samples (finish_batch turns them into arrays; the DVL still ray-casts into the
    batch's world then)."""

    specs: list
    truth: object  # dynamics.truth.TruthRecorder
    dvl: DVL
    imu: IMU
    depth: DepthSensor


def run_batch(cfg: dict, specs: list[TrajectorySpec]) -> RanBatch:
    """The simulation of a batch (simulate_batch without finish_batch)."""
    ds = cfg["dataset"]
    dt = ds["dt_s"]
    n = len(specs)
    seeds = [_ss(s.seed_entropy, s.index, PLAN_STREAMS["vehicle"]) for s in specs]
    world = World(
        ds["vehicle"],
        n=n,
        dt=dt,
        currents=[s.current for s in specs],
        current_seed=seeds,
        seabed=Seabed.shared(seabed_config(cfg)),  # the same for every batch
        waves=[s.waves for s in specs],
        wave_seed=seeds,
    )
    missions = [s.mission for s in specs]
    MissionController.initial_state(world, missions, origin_ne_m=np.array([s.origin_ne_m for s in specs]))
    control_every = max(1, int(round(0.1 / dt)))
    controller = MissionController(world, missions, control_every * dt)
    dvl_cfg = dvl_config(cfg)
    dvl = DVL(
        dvl_cfg,
        seeds,
        per_vehicle=[s.dvl_errors for s in specs],
        latency_range_s=latency_grid_range(dvl_error_ranges(cfg), dvl_cfg.latency_s, dt),
    )
    imu = IMU(imu_config(cfg), seeds, gravity=world.vehicle.hydro["hydro_gravity"])
    depth = DepthSensor(depth_config(cfg), seeds)
    try:
        truth = run(
            world,
            ds["duration_s"],
            controller,
            control_every=control_every,
            record_every=int(round(1.0 / (ds["truth_rate_hz"] * dt))),
            sensors=[dvl, imu, depth],
            finish=False,
        )
    except SimulationDiverged as exc:  # name the trajectory, not its place in the batch
        label = f"trajectory {specs[exc.vehicle].index:06d} (seed {ds['seed']})"
        raise SimulationDiverged(exc.vehicle, exc.detail, label) from None
    return RanBatch(list(specs), truth, dvl, imu, depth)


def finish_batch(batch: RanBatch, vehicles: slice | None = None) -> list[tuple[int, dict]]:
    """A simulated batch's records per trajectory: (index, {group: {name: array}}); vehicles: those
    trajectories only (a slice of the batch, step 1), the same bits as in the whole batch's records.
    Once per batch, or once per vehicle: the sensors draw their noise here."""
    truth = batch.truth.result(vehicles)
    imu_all = batch.imu.result(vehicles)
    imu_rec = {k: v for k, v in imu_all.items() if not k.startswith("true_")}  # truth/ has them at CO
    records = {"dvl": batch.dvl.result(vehicles), "imu": imu_rec, "depth": batch.depth.result(vehicles)}
    out = []
    for i, s in enumerate(batch.specs[vehicles or slice(None)]):
        groups = {"truth": {"time_s": truth.time_s, **{k: v[:, i] for k, v in truth.arrays.items()}}}
        for g, rec in records.items():
            groups[g] = {
                k: (v if k == "time_s" or (k == "measured_at_s" and v.ndim == 1) else v[:, i]) for k, v in rec.items()
            }
        out.append((s.index, groups))
    return out


# ------------------------------------------------------------------ HDF5
_FIELD_DOCS = field_docs()


#: groups whose float arrays dataset.float32 narrows (time stamps stay float64)
FLOAT32_GROUPS = ("truth", "imu")


def write_trajectory(
    f: h5py.File, spec: TrajectorySpec, groups: dict, cfg: dict, flush: bool = True, encoded: dict | None = None
) -> int:
    """Write one trajectory group; its `complete` attribute is set last. Returns bytes stored.
    flush=False: the caller flushes the file (the writers beside the simulation, once per batch).
    encoded: its gzip arrays' chunks from encode_trajectory (the same bytes, compressed beforehand)."""
    name = f"trajectories/{spec.index:06d}"
    if name in f:
        del f[name]
    ds = cfg["dataset"]
    storage = (ds.get("compression", "gzip"), ds.get("compression_level", 1))
    stored = _stored_groups(groups, ds)
    template = _trajectory_template(stored, *storage)
    f.copy(template.root, name)  # empty arrays with their attributes, the scales not yet attached
    g = f[name]
    template.links.write(g.id)
    g.attrs["vehicle"] = ds["vehicle"]
    g.attrs["mission"] = json.dumps(spec.mission, sort_keys=True)
    g.attrs["current"] = json.dumps(dataclasses.asdict(spec.current), sort_keys=True)
    g.attrs["waves"] = json.dumps(dataclasses.asdict(spec.waves), sort_keys=True)
    g.attrs["origin_ne_m"] = np.array(spec.origin_ne_m)
    g.attrs["seed"] = json.dumps({"entropy": spec.seed_entropy, "spawn_key": [spec.index]})
    g.attrs["duration_s"] = ds["duration_s"]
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


def write_records(f: h5py.File, records: list, by_index: dict, cfg: dict, encoded=None, written=None) -> None:
    """Write a batch's trajectories, records [(index, groups)] in order, into `f` (flushed by the caller
    or when it is closed); encoded: encode_ahead's list (None, or None for a trajectory: compressed as
    it is written); written(): called after each trajectory (a progress bar's update)."""
    for k, (index, groups) in enumerate(records):
        write_trajectory(f, by_index[index], groups, cfg, flush=False, encoded=encoded[k] if encoded else None)
        if written is not None:
            written()


def encode_trajectory(groups: dict, cfg: dict) -> dict:
    """{(group, array): chunks} of a trajectory's gzip arrays, compressed as write_trajectory would
    (chunks.encode_chunks): the CPU-heavy part of writing, done before the file is touched."""
    ds = cfg["dataset"]
    storage = (ds.get("compression", "gzip"), ds.get("compression_level", 1))
    stored = _stored_groups(groups, ds)
    template = _trajectory_template(stored, *storage)
    return {(g, k): encode_chunks(stored[g][k], shape, storage[1]) for (g, k), shape in template.gzip_chunks.items()}


def _stored_groups(groups: dict, ds: dict) -> dict:
    """{group: {name: array as stored}}: dataset.float32 narrows the float arrays of FLOAT32_GROUPS."""
    narrow = ds.get("float32", False)
    return {
        g: {k: _stored(v, narrow and g in FLOAT32_GROUPS and k != "time_s") for k, v in arrays.items()}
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
                annotate_dataset(d, *_FIELD_DOCS.get(gname, {}).get(k, ("-", "-", "")))
            attach_scales_low(sub.id, {k: v.shape for k, v in arrays.items()}, root)
        links = ScaleLinks(root)
        links.remove_from(root)  # a copy's own are written after the copy
        _TEMPLATES[key] = _Template(mem, root, gzip_chunks, links)
    return _TEMPLATES[key]


#: how a one-worker run writes its batches (generate's `writer`)
WRITERS = ("inline", "thread", "process", "fork")


def default_writer(n_batches: int) -> str:
    """generate's writer when none is given: with several batches and more than one CPU, "fork" where
    this process may fork (process_context), else "thread"; "inline" when there is no next batch to
    simulate while one is written, or no second CPU to write it on."""
    if n_batches < 2 or (os.cpu_count() or 1) < 2:
        return "inline"
    return "fork" if process_context().get_start_method() == "fork" else "thread"


class _Progress:
    """The console progress display counting trajectories, with the simulated seconds per wall second."""

    def __init__(self, total: int, done: int, sim_s_each: float, enabled: bool):
        self.bar = console.progress(total=total, desc="generate", unit="trajectories", initial=done, enabled=enabled)
        self.each, self.new, self.t0 = sim_s_each, 0, time.perf_counter()

    def update(self):
        self.new += 1
        el = time.perf_counter() - self.t0
        self.bar.set_postfix_str(f"{self.new * self.each / el:,.0f} simulated s/s" if el > 0 else "", refresh=False)
        self.bar.update(1)

    def close(self):
        self.bar.close()


def _batches(specs, size):
    return [specs[i : i + size] for i in range(0, len(specs), size)]


def generate(
    cfg: dict,
    out: str | Path,
    workers: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    writer: str | None = None,
) -> dict:
    """Generate the dataset of a configuration into `out`; returns a summary dict. writer (one
    worker): "fork" finishes, compresses and writes batch b in a forked child while batch b + 1 is
    simulated, "thread" does it in a thread (the compiled stepping releases the GIL), "process"
    finishes it in a thread and writes it in a second process fed through a pipe, "inline" after
    each batch; None: default_writer (docs/benchmarks.md measures the four). Several local workers
    write their batches into the file themselves, one at a time."""
    if writer not in (None, *WRITERS):
        raise ConfigError(f"writer must be one of {', '.join(WRITERS)}, got {writer!r}")
    if writer == "fork" and process_context().get_start_method() != "fork":
        told = os.environ.get(START_METHOD_ENV, "").strip() == "spawn"
        why = (
            f"{START_METHOD_ENV}=spawn"
            if told
            else "it is not on Linux, runs another Python thread or has loaded torch"
        )
        raise ConfigError(
            f"writer fork: this process may not fork ({why}); use the thread writer, or set {START_METHOD_ENV}=fork "
            "to fork anyway"
        )
    cfg = validate_config(cfg)
    out = Path(out)
    tmp = out.with_name(out.name + ".partial")
    check_output_path(out, overwrite)
    if tmp.exists() and not resume:
        raise ConfigError(f"{tmp} is left from an interrupted run; pass --resume to continue it, or delete it")
    if workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {workers}")
    check_disk_space(cfg, out)
    check_memory(cfg, workers)
    client = _connect(scheduler) if scheduler else None
    specs = plan(cfg)
    out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    mode = "a" if (resume and tmp.exists()) else "w"
    try:
        output = _PartialFile(tmp, mode)
    except OSError as exc:
        if mode == "a":
            raise ConfigError(f"{tmp}: cannot be opened to resume ({exc}); delete it to start over") from None
        raise ConfigError(f"{tmp}: cannot be created ({exc})") from None
    try:
        done = _fill(output, mode, cfg, specs, workers, client, progress, writer)
    except (SimulationDiverged, SensorConfigError, WriteFailed) as exc:
        raise ConfigError(f"{exc}; the trajectories finished so far are kept in {tmp} (--resume continues)") from None
    except (OSError, KeyError) as exc:
        if mode != "a":
            raise
        raise ConfigError(
            f"{tmp}: damaged, cannot resume ({type(exc).__name__}: {exc}); delete it to start over"
        ) from None
    finally:
        output.close()
        if client is not None:
            client.close()
    os.replace(tmp, out)
    return _summary(out, specs, done, cfg, time.perf_counter() - t0)


def _connect(scheduler: str):
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs the 'distributed' package (pip install distributed)") from None
    try:
        return Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"--scheduler {scheduler}: cannot connect ({exc})") from None


class _PartialFile:
    """The .partial file being filled: `f` is its open h5py.File, except while local workers write
    into it themselves (lent): an HDF5 file has one writer at a time, so this process closes it and
    reopens it after them."""

    def __init__(self, path: Path, mode: str):
        self.path = path
        self.f = open_for_writing(path, mode)

    @contextlib.contextmanager
    def lent(self):
        self.f.flush()
        self.f.close()
        try:
            yield str(self.path)
        finally:
            self.f = open_for_writing(self.path, "a")

    def close(self):
        self.f.close()


def _fill(output, mode, cfg, specs, workers, client, progress, writer=None) -> set:
    """Write the missing trajectories of `specs` into the open file (output: a _PartialFile); returns
    the indices that were already complete."""
    f = output.f
    if mode == "a":
        keep_verified(f, to_json(cfg), cfg)  # config, vehicle file, format, checksums
    else:
        write_root_attributes(
            f, to_json(cfg), cfg["dataset"]["seed"], {s.index: s.split for s in specs}, "vdot_b,a_inertial_b"
        )
        stamp_partial(f, cfg)
        f.create_group("trajectories")
    done = {int(k) for k in f["trajectories"]}
    todo = [s for s in specs if s.index not in done]
    bar = _Progress(len(specs), len(done), cfg["dataset"]["duration_s"], enabled=progress)
    by_index = {s.index: s for s in specs}
    batches = _batches(todo, cfg["dataset"]["batch_size"])
    if writer is None:
        writer = default_writer(len(batches))
    if workers > 1 or client is not None:
        writer = "inline"  # local workers write their own batches; a cluster's come back here
    if workers > 1 and client is None:
        with output.lent() as path:  # the workers write into it, one at a time
            _run_writing_workers(cfg, batches, workers, path, bar)
        f = output.f
    elif writer == "process":
        with output.lent() as path:  # the writer process writes into it
            _simulate_beside_writer_process(cfg, batches, by_index, path, bar)
        f = output.f
    elif writer == "fork":
        with output.lent() as path:  # each batch's forked writer writes into it, one at a time
            _write_in_forks(cfg, batches, by_index, path, bar)
        f = output.f
    elif writer == "thread":
        _write_in_thread(f, cfg, batches, by_index, bar)
    else:
        for index, groups in _run_batches(cfg, batches, client):
            write_trajectory(f, by_index[index], groups, cfg)
            bar.update()
            del groups  # views of the whole batch's arrays: the next batch is simulated without them
    bar.close()
    f.attrs["n_trajectories"] = len(specs)
    f.attrs["complete"] = True
    return done


def _write_in_thread(f, cfg, batches, by_index, bar) -> None:
    """One worker: a thread finishes each batch and writes it into `f` while the next is simulated
    (_simulate_beside; World.advance, most of a batch's simulation, runs without the GIL). The file
    is only touched by the thread."""

    def write(records, encoded):
        write_records(f, records, by_index, cfg, encoded, written=bar.update)
        f.flush()  # once per batch, the unit an interrupted run loses (HDF5 calls hold the GIL)

    interval = sys.getswitchinterval()
    # after each compiled run between controller steps, the simulation waits for the GIL the writer
    # holds: Python's 5 ms switch interval bounds that wait, a 1 ms one shortens it (5 % less wall
    # time over six alternating pairs of 6 x 20 x 100 s runs here: a one-off measurement, noisy host)
    sys.setswitchinterval(min(interval, WRITER_SWITCH_INTERVAL_S))
    try:
        _simulate_beside(cfg, batches, write, "auvsim-writer", encode_last=True)
    finally:
        sys.setswitchinterval(interval)


#: Python's thread switch interval [s] while a writer thread runs beside the simulation
WRITER_SWITCH_INTERVAL_S = 0.001


def _simulate_beside(cfg, batches, deliver, thread_name: str, encode_last: bool = False) -> None:
    """One worker: simulate batch after batch here while one thread finishes the previous one
    (finish_batch: the sensors' pings and noise, the truth's derived fields; it needs the batch's
    world) and calls deliver(records, encoded) with its trajectories (encoded: None, or their
    chunks from encode_ahead). The last batch is finished here while the thread still delivers the
    one before, and with encode_last compressed here too (up to ENCODE_AHEAD_BYTES): nothing
    overlaps its writing. A batch in the thread when the simulation fails or is interrupted is
    delivered whole first, so the file holds whole trajectories only."""
    from concurrent.futures import ThreadPoolExecutor

    def finish_and_deliver(batch):
        if isinstance(batch, RanBatch):
            deliver(finish_batch(batch), None)
        else:
            deliver(*batch)

    with ThreadPoolExecutor(1, thread_name_prefix=thread_name) as pool:
        pending = None
        for j, b in enumerate(batches):
            try:
                batch = run_batch(cfg, b)
                if j == len(batches) - 1 and pending is not None:  # here, while the thread delivers the one before
                    records = finish_batch(batch)
                    batch = (records, encode_ahead(records, cfg) if encode_last else None)
                    del records
            finally:
                if pending is not None:
                    pending.result()  # the previous batch is delivered (or its error raised) first
                    pending = None
            pending = pool.submit(finish_and_deliver, batch)
            del batch
        if pending is not None:
            pending.result()


def _write_in_forks(cfg, batches, by_index, path: str, bar) -> None:
    """One worker: after each batch's simulation a forked child (_BatchWriter) finishes, compresses and
    writes that batch into `path` (closed here meanwhile) while this process simulates the next. The
    child finds the batch in its copy of this process's memory (nothing is pickled or sent) and runs
    under its own GIL, so neither waits for the other's Python. One child at a time: the one before is
    waited for, and its error raised, before the next is forked. Nothing overlaps the last batch's
    writing, so a child finishes and writes its first LAST_BATCH_CHILD_SHARE of the trajectories while
    this process finishes and compresses the rest (encode_ahead), which it writes after the child. A
    child ignores Ctrl-C and writes its batch to the end, and is waited for when the simulation fails
    or is interrupted, so the file holds whole trajectories."""
    child = None
    try:
        for j, b in enumerate(batches):
            batch = run_batch(cfg, b)
            if child is not None:
                child, last = None, child
                last.join(bar)
            if j < len(batches) - 1:
                child = _BatchWriter(batch, path, cfg, by_index)
                del batch  # the child has it: this process simulates the next without it
                continue
            n = len(batch.specs)
            m = max(1, int(round(LAST_BATCH_CHILD_SHARE * n)))  # one: all of it
            child = _BatchWriter(batch, path, cfg, by_index, vehicles=slice(0, m))
            own = finish_batch(batch, slice(m, n)) if m < n else []  # while the child does its share
            del batch
            encoded = encode_ahead(own, cfg)
            child, last = None, child
            last.join(bar)
            with open_for_writing(path, "a") as f:
                write_records(f, own, by_index, cfg, encoded, written=bar.update)
    except BaseException:
        if child is not None:  # the batch in hand is written whole first
            child.join(bar, raise_error=False)
        raise


#: the share of the last batch's trajectories its child finishes and writes while this process
#: finishes and compresses the others, which it writes after the child (nothing else is left to
#: overlap them with). Per trajectory: the child's whole work w_c, this process's finishing and
#: compressing p, its HDF5 calls h; both end together at x = p / (w_c + p), then h (1 − x) more.
#: Timed here (2 cores, one timeline each, ms per trajectory): 400 s trajectories w_c 141, p 101 (x =
#: 0.42); 50 s ones w_c 25, p 15 (x = 0.38). The child finished a trajectory more slowly than this
#: process in both (cause not isolated), so a share of 0.5 would keep this process waiting
LAST_BATCH_CHILD_SHARE = 0.4


class _BatchWriter:
    """A forked child that finishes one simulated batch (or those of its vehicles), writes their
    trajectories into the dataset at `path` and exits. join() waits for it (a Ctrl-C meanwhile is
    raised after it) and raises WriteFailed with its error."""

    def __init__(self, batch: RanBatch, path: str, cfg: dict, by_index: dict, vehicles: slice | None = None):
        import multiprocessing as mp

        ctx = mp.get_context("fork")
        self.answer, child_end = ctx.Pipe(duplex=False)
        self.n = len(batch.specs[vehicles or slice(None)])
        args = (batch, path, cfg, by_index, child_end, vehicles)
        self.proc = ctx.Process(target=_write_batch, args=args, name="auvsim-batch")
        self.proc.start()
        child_end.close()

    def join(self, bar, raise_error: bool = True) -> None:
        """Wait for the child; the bar counts its trajectories once they are written."""
        interrupted = None
        while True:  # the file is this process's again only once the child has ended
            try:
                self.proc.join()
                break
            except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: raised again once the child is gone
                interrupted = exc
        try:  # its answer (short: it fits the pipe, so the child did not wait for it to be read)
            message = self.answer.recv() if self.answer.poll() else None
        except EOFError:
            message = None
        self.answer.close()
        if message == "done":
            for _ in range(self.n):
                bar.update()
        if interrupted is not None:
            raise interrupted
        if message != "done" and raise_error:
            why = message or f"it ended unexpectedly (exit code {self.proc.exitcode})"
            raise WriteFailed(f"the batch writer failed: {why}")


def _write_batch(batch: RanBatch, path: str, cfg: dict, by_index: dict, answer, vehicles: slice | None = None) -> None:
    """A batch writer's life (forked): finish the batch (or those of its vehicles), write their
    trajectories (each one's `complete` attribute last; closing the file flushes it), answer "done",
    or the error that stopped it."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and waits for this batch
    try:
        records = finish_batch(batch, vehicles)
        del batch
        with open_for_writing(path, "a") as f:
            write_records(f, records, by_index, cfg)
        answer.send("done")
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, which raises it
        try:
            answer.send(f"{type(exc).__name__}: {exc}"[:2000])  # fits the pipe: sent without the parent reading
        except OSError:
            pass
        _leave(1)
    _leave(0)


def _simulate_beside_writer_process(cfg, batches, by_index, path: str, bar) -> None:
    """The writer process's side: the thread hands each finished batch's trajectories to a writer
    process that writes them into `path` (lent to it), which finishes what it was given before it
    exits."""
    writer = WriterProcess(path, cfg)
    try:

        def hand_over(records, _encoded):
            for k, (index, groups) in enumerate(records):
                writer.send(by_index[index], groups, end_of_batch=k == len(records) - 1)
                bar.update()

        _simulate_beside(cfg, batches, hand_over, "auvsim-finisher")
    finally:
        writer.close()


class WriteFailed(OSError):
    """The writer process could not write a trajectory (its error in the message)."""


class WriterProcess:
    """A process that writes finished trajectories into a dataset file (which no one else has open
    meanwhile), fed through a pipe: per trajectory its spec and array layout (pickled), then each
    array's bytes. The pipe's writes release the GIL and block while the writer is behind, which
    bounds what is in flight. close() waits for the writer and raises its error, if any."""

    def __init__(self, path: str, cfg: dict):
        ctx = process_context()
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(
            target=_writer_main, args=(child, path, cfg, os.getpid()), name="auvsim-writer", daemon=True
        )
        self.proc.start()
        child.close()
        self.closed = False

    def send(self, spec: TrajectorySpec, groups: dict, end_of_batch: bool = False) -> None:
        arrays = [(g, k, np.ascontiguousarray(v)) for g, a in groups.items() for k, v in a.items()]
        try:
            self.conn.send((spec, [(g, k, v.dtype.str, v.shape) for g, k, v in arrays], end_of_batch))
            for _, _, v in arrays:
                if v.nbytes:
                    self.conn.send_bytes(v.reshape(-1).view(np.uint8))
        except (BrokenPipeError, ConnectionError, EOFError):
            self._raise_failure()

    def _raise_failure(self):
        message = "the writer process ended unexpectedly"
        try:
            if self.conn.poll(5.0):
                message = self.conn.recv()
        except (EOFError, OSError):
            pass
        self.closed = True
        self.proc.join(10.0)
        raise WriteFailed(f"the writer process failed: {message}")

    def close(self) -> None:
        """No more trajectories: wait until every one is written and the file closed."""
        if self.closed:
            return
        self.closed = True
        try:
            self.conn.send(None)
            answer = self.conn.recv()
        except (BrokenPipeError, ConnectionError, EOFError):
            answer = "the writer process ended unexpectedly"
        self.proc.join()
        self.conn.close()
        if answer != "done":
            raise WriteFailed(f"the writer process failed: {answer}")


def _writer_main(conn, path: str, cfg: dict, parent_pid: int) -> None:
    """The writer process: write each trajectory it receives into `path` (flushed at each batch's end),
    answer "done" when told there are no more, or the error that stopped it. Ctrl-C is the parent's
    to handle (it hands over the batch in hand and closes); the writer ends with its parent, though
    never in the middle of a trajectory."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    writing = threading.Lock()
    _exit_with_parent(parent_pid, guard=writing)
    try:
        with open_for_writing(path, "a") as f:
            while (message := conn.recv()) is not None:
                spec, layout, end_of_batch = message
                groups: dict = {}
                for g, k, dtype, shape in layout:
                    v = np.empty(shape, np.dtype(dtype))
                    if v.nbytes and conn.recv_bytes_into(v.reshape(-1).view(np.uint8)) != v.nbytes:
                        raise ValueError(f"trajectory {spec.index:06d}: {g}/{k} arrived short")
                    groups.setdefault(g, {})[k] = v
                with writing:
                    write_trajectory(f, spec, groups, cfg, flush=end_of_batch)
        conn.send("done")  # the file is closed
        _leave(0)  # no interpreter teardown (0.2 s) for the parent to wait for
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, which raises it
        try:
            conn.send(f"{type(exc).__name__}: {exc}")
        except OSError:
            pass
        raise SystemExit(1) from None


def _summary(out, specs, done, cfg, wall) -> dict:
    """What generate() did: `done` are the indices that were complete before this run."""
    nbytes = out.stat().st_size
    todo = [s for s in specs if s.index not in done]
    sim_s = len(todo) * cfg["dataset"]["duration_s"]
    return {
        "file": str(out),
        "trajectories": len(specs),
        "simulated_now": len(todo),
        "resumed_kept": len(done),
        "simulated_s": sim_s,
        "wall_s": round(wall, 2),
        "simulated_s_per_wall_s": round(sim_s / wall, 1) if wall > 0 else None,
        "file_bytes": nbytes,
        "bytes_per_trajectory": int(nbytes / max(len(specs), 1)),
        "splits": {k: sum(1 for s in specs if s.split == k) for k in ("train", "val", "test")},
    }


def _run_batches(cfg, batches, client):
    """Yield (index, groups) as batches finish, in completion order: on a Dask cluster when a
    client is given, else in this process (local workers go through _run_writing_workers)."""
    if client is not None:
        from distributed import as_completed

        futures = [client.submit(simulate_batch, cfg, b, pure=False) for b in batches]
        for fut in as_completed(futures):
            yield from fut.result()
        return
    for b in batches:
        yield from simulate_batch(cfg, b)


#: in a local worker process: the lock of the output file the workers share (set by
#: _writing_worker_init), and this process's own, held while it writes (its watchdog waits for it)
_WRITE_LOCK = None
_WRITING = threading.Lock()


def _run_writing_workers(cfg, batches, workers: int, path: str, bar) -> None:
    """Local parallel generation: worker processes simulate batches and each writes its own into the
    dataset at `path` (closed here meanwhile), holding a lock they share, so that nothing is copied
    twice and this process does no per-trajectory work. On an error or Ctrl-C the batches not started
    are cancelled and the ones being written are finished first, so the file holds whole trajectories."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = process_context()
    lock = ctx.Lock()
    pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_writing_worker_init, initargs=(os.getpid(), lock))
    try:
        futures = [pool.submit(simulate_and_write, cfg, b, path) for b in batches]
        for fut in as_completed(futures):
            for _ in fut.result():
                bar.update()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


#: environment variable that sets how local workers and the writer process start: fork or spawn
START_METHOD_ENV = "AUVSIM_START_METHOD"


def process_context():
    """How local workers and the writer process start. Forked on Linux when this process runs no other
    Python thread and has not loaded torch (whose thread pools are not fork-safe), else spawned;
    AUVSIM_START_METHOD=fork|spawn overrides. A forked child starts with this process's imports and
    loaded numba caches; a spawned one first starts an interpreter and imports the generator
    (docs/benchmarks.md times both).
    The native threads numpy's and scipy's OpenBLAS start at import are fork-safe (OpenBLAS resets its
    pool in the child). Both ways compute the same bytes."""
    import multiprocessing as mp

    method = os.environ.get(START_METHOD_ENV, "").strip()
    if method not in ("", "fork", "spawn"):
        raise ConfigError(f"{START_METHOD_ENV}={method!r}: use fork or spawn")
    if not method:
        alone = threading.active_count() == 1 and "torch" not in sys.modules
        method = "fork" if sys.platform.startswith("linux") and alone else "spawn"
    return mp.get_context(method)


def _writing_worker_init(parent_pid: int, lock) -> None:
    global _WRITE_LOCK
    _WRITE_LOCK = lock
    _exit_with_parent(parent_pid, guard=_WRITING)
    _skip_teardown()


def _skip_teardown() -> None:
    """Worker initialiser: end the process at exit without tearing its interpreter down (numba's,
    MuJoCo's and h5py's modules: about 0.2 s the parent waits for after the last batch). It exits
    when the pool tells it to, after its last task: its files are closed by then and its results
    sent (the pool's result queue writes synchronously); no queue of its own is left to flush."""
    import atexit

    atexit.register(_leave, 0)


def _leave(code: int) -> None:
    """End this (worker) process at once, its output streams flushed: no interpreter teardown."""
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            stream.flush()
    os._exit(code)


def simulate_and_write(cfg: dict, specs: list, path: str) -> list[int]:
    """Worker side of local parallel generation: simulate a batch, then append it to the dataset at
    `path` while holding the workers' lock (finished, compressed and written as in one process: the
    same bytes); returns the trajectory indices written."""
    results = simulate_batch(cfg, specs)
    by_index = {s.index: s for s in specs}
    encoded = encode_ahead(results, cfg)  # compressed before taking the lock: the lock is held for less
    with _WRITING, _WRITE_LOCK, open_for_writing(path, "a") as f:
        write_records(f, results, by_index, cfg, encoded)  # closing flushes
    return [index for index, _ in results]


#: compressed bytes encode_ahead holds per batch: a local worker's before it takes the file's lock (two
#: workers' writes collide less when the lock covers HDF5 calls only), the writer thread's last batch
ENCODE_AHEAD_BYTES = 128 * 2**20


def encode_ahead(records: list, cfg: dict, budget: int = ENCODE_AHEAD_BYTES) -> list:
    """encode_trajectory's chunks of each of a batch's trajectories, in order, until `budget` bytes of
    them are held; None for the rest (compressed as they are written)."""
    out = []
    for _, groups in records:
        enc = encode_trajectory(groups, cfg) if budget > 0 else None
        budget -= sum(len(b) for chunks in (enc or {}).values() for _, b in chunks)
        out.append(enc)
    return out


def _exit_with_parent(parent_pid: int, period_s: float = 1.0, guard: threading.Lock | None = None) -> None:
    """Worker initialiser: a daemon thread that ends the worker once its parent is gone
    (kill -9 of generate.py would otherwise leave the workers simulating for minutes); with a
    guard (the lock this worker holds while it writes), never in the middle of a write (it waits
    for the guard, at most a minute)."""

    def watch():
        while True:
            time.sleep(period_s)
            if os.getppid() != parent_pid:
                if guard is not None:
                    guard.acquire(timeout=60.0)
                os._exit(3)

    threading.Thread(target=watch, daemon=True).start()
