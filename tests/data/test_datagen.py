"""generate.py and auvsim.data.generate: reproducible, safe, resumable HDF5 datasets."""

import json
import os
import sys
import threading

import h5py
import numpy as np
import pytest

from auvsim.data import batches, store, writers
from auvsim.data import generate as datagen
from auvsim.data import workers as genworkers
from auvsim.data.config import ConfigError, build_config, load_preset, validate_config
from auvsim.data.generate_cli import main as generate_main
from auvsim.data.reader import DatasetError, open_dataset
from auvsim.data.windows import load_windows


def tiny(**dataset):
    cfg = load_preset("quick")
    cfg["dataset"].update({"trajectories": 4, "duration_s": 20.0, "batch_size": 2, **dataset})
    return cfg


def arrays(path):
    out = {}
    with h5py.File(path, "r") as f:

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]

        f.visititems(visit)
    return out


def assert_same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def scales(path):
    """{array: [scale names per axis], is_scale} of every array but the axisN scales: the dimension
    scales as a reader of the file sees them, trajectory prefix removed."""
    out = {}
    with h5py.File(path, "r") as f:

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and not name.rsplit("/", 1)[-1].startswith("axis"):
                home = "/" + "/".join(name.split("/")[:2]) + "/"
                out[name] = [[s.name.replace(home, "") for s in d.values()] for d in obj.dims], obj.is_scale

        f.visititems(visit)
    return out


def generate_together_and_apart(cfg, tmp_path, workers_apart=1):
    """Generate cfg in one batch and again one trajectory per batch; assert the arrays are identical.
    Returns the path of the batched file."""
    together, apart = tmp_path / "together.h5", tmp_path / "apart.h5"
    datagen.generate(cfg, together, workers=1, progress=False)
    cfg_apart = json.loads(json.dumps(cfg))
    cfg_apart["dataset"]["batch_size"] = 1
    datagen.generate(cfg_apart, apart, workers=workers_apart, progress=False)
    assert_same(arrays(together), arrays(apart))
    return together


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    p = tmp_path_factory.mktemp("ref") / "ref.h5"
    datagen.generate(tiny(), p, workers=1, progress=False)
    return p


def test_same_arrays_whatever_workers_and_batch_size(reference, tmp_path, monkeypatch):
    """Two spawned workers here (a fresh process forks them: the next test)."""
    monkeypatch.setenv(genworkers.START_METHOD_ENV, "spawn")
    p = tmp_path / "w2.h5"
    datagen.generate(tiny(batch_size=1), p, workers=2, progress=False)
    assert_same(arrays(reference), arrays(p))
    assert scales(p) == scales(reference)  # attached by the parent to the copied groups


FORKED = """
import json, sys
from auvsim.data import generate as g, workers as w
cfg, out, how = json.loads(sys.argv[1]), sys.argv[2], sys.argv[3]
print(w.process_context().get_start_method())
g.generate(cfg, out, progress=False, **({"workers": 2} if how == "workers" else {"writer": how}))
"""


@pytest.mark.parametrize("how", ["workers", "fork"])
def test_forked_workers_and_writer_give_the_same_arrays(reference, tmp_path, how):
    """A fresh process (one thread, no torch) forks its two workers, or a writer child per batch:
    the arrays and scales of one process writing in line."""
    import subprocess

    p = tmp_path / "forked.h5"
    env = {k: v for k, v in os.environ.items() if k != genworkers.START_METHOD_ENV}
    run = subprocess.run(
        [sys.executable, "-c", FORKED, json.dumps(tiny(batch_size=1)), str(p), how],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["fork"]
    assert_same(arrays(reference), arrays(p))
    assert scales(p) == scales(reference)


def test_workers_are_spawned_beside_threads_or_torch(monkeypatch):
    """Forking is kept for a process with no other Python thread and no torch; the environment
    variable overrides, and a wrong value is refused by name."""
    monkeypatch.delenv(genworkers.START_METHOD_ENV, raising=False)
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    monkeypatch.delitem(sys.modules, "torch", raising=False)
    assert genworkers.process_context().get_start_method() == "fork"
    monkeypatch.setattr(threading, "active_count", lambda: 2)  # e.g. a tqdm monitor or a user's thread
    assert genworkers.process_context().get_start_method() == "spawn"
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    monkeypatch.setitem(sys.modules, "torch", object())
    assert genworkers.process_context().get_start_method() == "spawn"
    monkeypatch.setenv(genworkers.START_METHOD_ENV, "fork")
    assert genworkers.process_context().get_start_method() == "fork"
    monkeypatch.setenv(genworkers.START_METHOD_ENV, "forkserver")
    with pytest.raises(ConfigError, match="AUVSIM_START_METHOD='forkserver': use fork or spawn"):
        genworkers.process_context()


def test_a_progress_bar_starts_no_thread():
    """tqdm's monitor thread would make generation spawn its workers instead of forking them."""
    import io

    from auvsim import console

    before = threading.active_count()
    bar = console._bar_class()(total=3, file=io.StringIO())
    bar.update()
    assert threading.active_count() == before
    bar.close()


def test_forked_batch_writers_give_the_same_arrays(reference, tmp_path, monkeypatch):
    """writer="fork": a child forked after each batch writes it while the next is simulated; the last
    batch (nothing left to overlap) is finished here, a child stores its first trajectory while this
    process compresses the second, which it stores after the child. The reference's arrays and
    scales; every trajectory counted on the bar; each batch freed here once its child has it."""
    import weakref

    monkeypatch.setenv(genworkers.START_METHOD_ENV, "fork")
    parent, written, counted, recorders, leaks, finished = os.getpid(), [], [], [], [], []
    real_write, real_run, real_update = store.write_trajectory, batches.run_batch, datagen._Progress.update
    real_finish = batches.RanBatch.finish

    def finish(self):
        if os.getpid() == parent:
            finished.append([s.index for s in self.specs])
        return real_finish(self)

    def write_trajectory(f, spec, groups, cfg, flush=True, encoded=None):
        if os.getpid() == parent:
            written.append((spec.index, encoded is not None))
        return real_write(f, spec, groups, cfg, flush=flush, encoded=encoded)

    def run_batch(cfg, specs):  # batch j starts: the batches before it are gone from this process
        import gc

        gc.collect()
        leaks.extend(k for k, ref in enumerate(recorders) if ref() is not None)
        batch = real_run(cfg, specs)
        recorders.append(weakref.ref(batch.truth))
        return batch

    monkeypatch.setattr(store, "write_trajectory", write_trajectory)
    monkeypatch.setattr(batches, "run_batch", run_batch)
    monkeypatch.setattr(batches.RanBatch, "finish", finish)
    monkeypatch.setattr(datagen._Progress, "update", lambda self: (counted.append(1), real_update(self))[1])
    p = tmp_path / "fork.h5"
    datagen.generate(tiny(), p, workers=1, progress=False, writer="fork")  # batches (0, 1) and (2, 3)
    assert written == [(3, True)] and finished == [[2, 3]]
    assert len(counted) == 4 and len(recorders) == 2 and not leaks
    assert sorted(x.name for x in tmp_path.iterdir()) == ["fork.h5"]
    assert_same(arrays(reference), arrays(p))
    assert scales(p) == scales(reference)


@pytest.mark.parametrize("how", ["raises", "dies"])
def test_a_failing_batch_writer_is_reported_and_keeps_what_it_wrote(tmp_path, monkeypatch, how):
    """The child writing batch 2 fails (an error, or it dies): generation raises that, and the .partial
    keeps the trajectories of the batches before, whole, for --resume."""
    monkeypatch.setenv(genworkers.START_METHOD_ENV, "fork")
    parent, real = os.getpid(), store.write_trajectory

    def write_trajectory(f, spec, groups, cfg, **kw):
        if spec.index == 2 and os.getpid() != parent:
            if how == "dies":
                os._exit(7)
            raise OSError("no space left on device")
        return real(f, spec, groups, cfg, **kw)

    monkeypatch.setattr(store, "write_trajectory", write_trajectory)
    out = tmp_path / "d.h5"
    why = r"OSError: no space left on device" if how == "raises" else r"it ended unexpectedly \(exit code 7\)"
    with pytest.raises(ConfigError, match=rf"batch writer failed: {why}.*kept in"):
        datagen.generate(tiny(batch_size=1), out, workers=1, progress=False, writer="fork")
    with h5py.File(tmp_path / "d.h5.partial", "r") as f:
        complete = sorted(k for k in f["trajectories"] if f[f"trajectories/{k}"].attrs.get("complete", False))
    assert complete == ["000000", "000001"]


def test_a_ctrl_c_while_waiting_for_a_batch_writer_lets_it_finish(reference, tmp_path, monkeypatch):
    """Ctrl-C lands while this process waits for the (slow) child writing batch 0: the child still
    writes its batch whole, and the interruption is raised only once the child is gone; --resume
    completes the file."""
    import multiprocessing as mp
    import multiprocessing.process
    import time

    monkeypatch.setenv(genworkers.START_METHOD_ENV, "fork")
    parent, real_write, real_join = os.getpid(), store.write_trajectory, mp.process.BaseProcess.join
    interrupts = []

    def write_trajectory(f, spec, groups, cfg, **kw):
        if os.getpid() != parent:
            time.sleep(1.0)  # still writing when the interruption comes
        return real_write(f, spec, groups, cfg, **kw)

    def join(self, timeout=None):
        if not interrupts:
            interrupts.append(1)
            raise KeyboardInterrupt
        return real_join(self, timeout)

    monkeypatch.setattr(store, "write_trajectory", write_trajectory)
    monkeypatch.setattr(mp.process.BaseProcess, "join", join)
    out = tmp_path / "d.h5"
    with pytest.raises(KeyboardInterrupt):
        datagen.generate(tiny(batch_size=1), out, workers=1, progress=False, writer="fork")
    assert interrupts and not mp.active_children()  # the child was waited for before the raise
    with h5py.File(tmp_path / "d.h5.partial", "r") as f:
        assert sorted(f["trajectories"]) == ["000000"] and f["trajectories/000000"].attrs["complete"]
    monkeypatch.setattr(store, "write_trajectory", real_write)
    datagen.generate(tiny(batch_size=1), out, resume=True, progress=False, writer="fork")
    assert_same(arrays(reference), arrays(out))


def test_a_simulation_that_fails_waits_for_the_batch_being_written(tmp_path, monkeypatch):
    """Batch 1 diverges while the (slow) child still writes batch 0: the error is raised once the
    child has written batch 0 whole, which the .partial keeps for --resume."""
    import multiprocessing as mp
    import time

    from auvsim.dynamics.world import SimulationDiverged

    monkeypatch.setenv(genworkers.START_METHOD_ENV, "fork")
    parent, real_write, real_run, calls = os.getpid(), store.write_trajectory, batches.run_batch, []

    def write_trajectory(f, spec, groups, cfg, **kw):
        if os.getpid() != parent:
            time.sleep(1.0)  # still writing when the simulation fails
        return real_write(f, spec, groups, cfg, **kw)

    def run_batch(cfg, specs):
        calls.append(1)
        if len(calls) == 2:
            raise SimulationDiverged(0, "diverged at t = 1 s: test", "trajectory 000001")
        return real_run(cfg, specs)

    monkeypatch.setattr(store, "write_trajectory", write_trajectory)
    monkeypatch.setattr(batches, "run_batch", run_batch)
    with pytest.raises(ConfigError, match=r"trajectory 000001 diverged.*kept in"):
        datagen.generate(tiny(batch_size=1), tmp_path / "d.h5", workers=1, progress=False, writer="fork")
    assert not mp.active_children()
    with h5py.File(tmp_path / "d.h5.partial", "r") as f:
        assert sorted(f["trajectories"]) == ["000000"] and f["trajectories/000000"].attrs["complete"]


def test_the_default_writer_forks_where_this_process_may(monkeypatch):
    """Several batches on several CPUs: a forked child per batch, the thread where forking is not safe;
    one batch, or one CPU: in line."""
    monkeypatch.delenv(genworkers.START_METHOD_ENV, raising=False)
    monkeypatch.delitem(sys.modules, "torch", raising=False)
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    assert [datagen.default_writer(n) for n in (1, 2)] == ["inline", "fork"]
    monkeypatch.setattr(threading, "active_count", lambda: 2)
    assert datagen.default_writer(2) == "thread"
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    assert datagen.default_writer(2) == "inline"


def test_the_fork_writer_is_refused_where_this_process_may_not_fork(tmp_path, monkeypatch):
    """Refused by name, with the reason, before anything is written."""
    monkeypatch.setenv(genworkers.START_METHOD_ENV, "spawn")
    with pytest.raises(ConfigError, match=r"writer fork: this process may not fork \(AUVSIM_START_METHOD=spawn\)"):
        datagen.generate(tiny(), tmp_path / "x.h5", progress=False, writer="fork")
    monkeypatch.delenv(genworkers.START_METHOD_ENV)
    monkeypatch.setattr(threading, "active_count", lambda: 2)
    with pytest.raises(ConfigError, match="may not fork .*another Python thread"):
        datagen.generate(tiny(), tmp_path / "x.h5", progress=False, writer="fork")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("writer", ["thread", "inline"])
def test_each_writer_gives_the_same_arrays(reference, tmp_path, writer):
    """A writer thread (batch b written while b + 1 is simulated; the default for several batches)
    and writing in line after each batch store the same arrays as the reference."""
    p = tmp_path / f"{writer}.h5"
    interval = sys.getswitchinterval()
    datagen.generate(tiny(batch_size=1), p, workers=1, progress=False, writer=writer)
    assert_same(arrays(reference), arrays(p))
    assert scales(p) == scales(reference)
    assert sys.getswitchinterval() == interval  # the thread's shorter switch interval is restored


def test_the_writer_thread_gets_the_last_batch_compressed(reference, tmp_path, monkeypatch):
    """Nothing overlaps the last batch's writing, so the simulating thread finishes and compresses it
    (encode_ahead) while the writer thread stores the batch before, then stores those chunks: the
    reference's arrays."""
    threads, written = [], {}
    real_encode, real_write = writers.encode_ahead, store.write_trajectory

    def encode_ahead(records, cfg, **kw):
        threads.append((threading.current_thread().name, [i for i, _ in records]))
        return real_encode(records, cfg, **kw)

    def write_trajectory(f, spec, groups, cfg, flush=True, encoded=None):
        written[spec.index] = encoded is not None
        return real_write(f, spec, groups, cfg, flush=flush, encoded=encoded)

    monkeypatch.setattr(writers, "encode_ahead", encode_ahead)
    monkeypatch.setattr(store, "write_trajectory", write_trajectory)
    p = tmp_path / "thread.h5"
    datagen.generate(tiny(batch_size=1), p, workers=1, progress=False, writer="thread")
    assert threads == [(threading.main_thread().name, [3])]
    assert written == {0: False, 1: False, 2: False, 3: True}
    assert_same(arrays(reference), arrays(p))


@pytest.mark.parametrize("writer", ["inline", "thread"])
def test_a_written_batch_is_freed_before_the_batch_after_next_is_simulated(tmp_path, monkeypatch, writer):
    """A trajectory's arrays are views of its whole batch's: holding one (the loop variable of the
    last trajectory written) kept the batch alive while the next was simulated, and a 2 x 64 x 400 s
    run in line peaked at 2.8 GB instead of 1.9. In line, batch b is gone when b + 1 starts; with the
    writer thread (b written while b + 1 simulates) when b + 2 starts."""
    import weakref

    run, finish, bases, recorders, leaks = batches.run_batch, batches.RanBatch.finish, [], [], []
    lag = 1 if writer == "inline" else 2

    def spy_run(cfg, specs):  # batch j starts: the records and recorders of batches up to j - lag are gone
        j = spy_run.calls
        spy_run.calls += 1
        for refs in (bases, recorders):
            leaks.extend(k for k, ref in enumerate(refs) if k <= j - lag and ref() is not None)
        batch = run(cfg, specs)
        recorders.append(weakref.ref(batch.truth))
        return batch

    def spy_finish(batch):
        out = finish(batch)
        root = out[0][1]["truth"]["pos_ned_m"]
        while root.base is not None:  # the whole batch's array the trajectory's is a view of
            root = root.base
        bases.append(weakref.ref(root))
        return out

    spy_run.calls = 0
    monkeypatch.setattr(batches, "run_batch", spy_run)
    monkeypatch.setattr(batches.RanBatch, "finish", spy_finish)
    datagen.generate(tiny(trajectories=4, batch_size=1), tmp_path / "x.h5", progress=False, writer=writer)
    assert len(bases) == len(recorders) == 4 and not leaks, f"batches {sorted(set(leaks))} still alive"


def test_chunks_compressed_beforehand_are_stored_byte_for_byte(tmp_path):
    """A worker compresses a batch before it takes the file's lock (encode_trajectory): every stored
    chunk is the one write_trajectory makes by itself."""
    cfg = build_config(tiny())
    spec = batches.plan(cfg)[0]
    (_, groups), *_ = batches.simulate_batch(cfg, [spec])
    stored = []
    for name, encoded in (("plain", None), ("ahead", store.encode_trajectory(groups, cfg))):
        with h5py.File(tmp_path / f"{name}.h5", "w") as f:
            store.write_trajectory(f, spec, groups, cfg, encoded=encoded)
            chunks = {}
            f.visititems(
                lambda k, d: (
                    chunks.update(
                        {
                            (k, i): d.id.read_direct_chunk(d.id.get_chunk_info(i).chunk_offset)
                            for i in range(d.id.get_num_chunks())
                        }
                    )
                    if isinstance(d, h5py.Dataset) and d.compression == "gzip"
                    else None
                )
            )
            stored.append(chunks)
    assert stored[0] and stored[0] == stored[1]
    assert len(store.encode_trajectory(groups, cfg)) == len({k for k, _ in stored[0]})  # every gzip array


def test_an_unknown_writer_is_refused_by_name(tmp_path):
    with pytest.raises(ConfigError, match="writer must be one of inline, thread, fork"):
        datagen.generate(tiny(), tmp_path / "x.h5", progress=False, writer="fast")
    assert not list(tmp_path.iterdir())


def scale_links(group):
    """{array: (scale names per axis, [(attached array, axis)] of a scale)} of a trajectory's group,
    names relative to it, read through the references themselves (DIMENSION_LIST, REFERENCE_LIST)."""
    out, f, home = {}, group.file, group.name + "/"

    def rel(ref):
        name = f[ref].name
        assert name.startswith(home), f"{name} lies outside {home}"
        return name[len(home) :]

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            dims = [[rel(r) for r in d] for d in obj.attrs["DIMENSION_LIST"]] if "DIMENSION_LIST" in obj.attrs else None
            refs = [(rel(r), int(k)) for r, k in obj.attrs["REFERENCE_LIST"]] if "REFERENCE_LIST" in obj.attrs else None
            out[name] = (dims, refs)

    group.visititems(visit)
    return out


def test_a_trajectory_copied_from_its_template_links_its_own_scales(reference, tmp_path):
    """Each trajectory group is copied from a template and its scales relinked (schema.ScaleLinks):
    every reference points into its own trajectory, and the links are those H5DS makes when the same
    arrays' scales are attached one by one (schema.attach_scales_low)."""
    from auvsim.data.schema import attach_scales_low

    with h5py.File(reference, "r") as f, h5py.File(tmp_path / "h5ds.h5", "w") as g:
        names = sorted(f["trajectories"])
        assert len(names) == 4
        for name in names:
            src, dst = f["trajectories"][name], g.create_group(name)
            for gname in ("truth", "dvl", "imu", "depth"):  # the generator's order (finish_batch), attached in it
                sub, new = src[gname], dst.create_group(gname)
                shapes = {k: d.shape for k, d in sub.items()}
                frames = {k: str(d.attrs.get("frame", "-")) for k, d in sub.items()}
                for k, d in sub.items():
                    new.create_dataset(k, shape=d.shape, dtype=d.dtype)
                attach_scales_low(new.id, shapes, dst, frames)
            links = scale_links(src)
            assert sum(d is not None for d, _ in links.values()) > 20 and sum(r is not None for _, r in links.values())
            assert links == scale_links(dst), name


def test_format_attributes_units_and_compression(reference):
    from auvsim.data.schema import COMPONENTS

    with h5py.File(reference, "r") as f:
        assert f.attrs["format"] == "auvsim-dataset" and f.attrs["format_version"] == 10
        assert f.attrs["complete"] and f.attrs["n_trajectories"] == 4
        cfg = json.loads(f.attrs["config"])
        assert cfg["dataset"]["trajectories"] == 4 and f.attrs["seed"] == 0 and "created" in f.attrs
        g = f["trajectories/000000"]
        for key in ("vehicle", "mission", "seed", "duration_s", "split", "complete"):
            assert key in g.attrs
        # each trajectory has its own component scales (v6; labelled v9): attaching never rewrites a
        # file-wide list
        assert not any(k.startswith("axis") or k in COMPONENTS for k in f)
        for tid in ("000000", "000003"):
            t = f[f"trajectories/{tid}"]
            assert t["truth/pos_ned_m"].dims[0][0].name == f"/trajectories/{tid}/truth/time_s"
            assert t["truth/pos_ned_m"].dims[1][0].name == f"/trajectories/{tid}/ned"
            assert t["truth/v_b_mps"].dims[1][0].name == f"/trajectories/{tid}/frd"
            attached = [f[r].name for r, _ in t["frd"].attrs["REFERENCE_LIST"]]
            assert len(attached) > 10 and all(name.startswith(f"/trajectories/{tid}/") for name in attached)
        scales = {k for k in g if k in COMPONENTS or k.startswith("axis")}
        assert set(g) - scales == {"truth", "dvl", "imu", "depth"} and {"ned", "frd", "wxyz", "beam"} <= scales
        n = 0

        def visit(name, obj):
            nonlocal n
            if isinstance(obj, h5py.Dataset):
                n += 1
                assert obj.attrs["units"] and obj.attrs["frame"], name
                if obj.size > 64:
                    assert obj.compression == "gzip", name

        f.visititems(visit)
        assert n > 40
        # the DVL group carries both acceleration labels at its stamps
        assert g["dvl/vdot_b_mps2"].shape == g["dvl/a_inertial_b_mps2"].shape == (21, 3)
        splits = [f[f"trajectories/{k}"].attrs["split"] for k in f["trajectories"]]
        assert sorted(splits) == sorted(["train", "train", "val", "test"])


def test_resume_keeps_finished_trajectories(reference, tmp_path, monkeypatch):
    p = tmp_path / "r.h5"
    partial = _interrupted_partial(tiny(), p, monkeypatch, writer=None)
    assert not p.exists()  # nothing that looks complete
    with h5py.File(partial, "r") as f:
        assert not f.attrs["complete"] and len(f["trajectories"]) == 2
    with pytest.raises(DatasetError, match="not an auvsim dataset|incomplete"):
        open_dataset(partial)
    with pytest.raises(ConfigError, match="pass --resume"):
        datagen.generate(tiny(), p, progress=False)
    with pytest.raises(ConfigError, match="another configuration"):
        datagen.generate(tiny(seed=5), p, resume=True, progress=False)
    summary = datagen.generate(tiny(), p, resume=True, progress=False)
    assert summary["resumed_kept"] == 2 and summary["simulated_now"] == 2
    assert_same(arrays(reference), arrays(p))


def test_existing_output_is_not_overwritten(reference):
    with pytest.raises(ConfigError, match="exists; pass --overwrite"):
        datagen.generate(tiny(), reference, progress=False)


def test_truncated_or_corrupted_files_raise_clear_errors(reference, tmp_path):
    data = reference.read_bytes()
    cut = tmp_path / "cut.h5"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match="truncated or corrupted"):
        ds = open_dataset(cut)
        for _tid, _arrays in ds:  # a truncation that keeps the header fails on reading
            pass
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(1000))
    with pytest.raises(DatasetError, match="truncated or corrupted"):
        open_dataset(junk)
    with pytest.raises(DatasetError, match="no such file"):
        open_dataset(tmp_path / "missing.h5")


@pytest.mark.parametrize(
    "section,key,value,message",
    [
        ("dataset", "trajectoriez", 3, "dataset: unknown key(s) ['trajectoriez']"),
        ("dataset", "duration_s", "long", "dataset.duration_s: expected float"),
        ("dataset", "trajectories", 0, "dataset.trajectories: 0 is outside"),
        ("dvl", "loss_probability", 1.5, "dvl.loss_probability: 1.5 is outside [0, 1]"),
        ("dvl", "horizontal_noise_mps", -0.1, "dvl.horizontal_noise_mps"),
        (
            "dvl",
            "outages",
            [{"start_s": 500.0, "end_s": 600.0}],
            "dvl.outages[0]: starts at 500.0 s, after the run ends",
        ),
        ("dvl", "beam_azimuths_deg", [0.0, 90.0], "dvl.beam_azimuths_deg: need at least 3 beams"),
        ("imu", "preset", "quantum", "imu.preset: unknown 'quantum'"),
        ("mission", "depth_m", [5.0, 80.0], "mission.depth_m: deepest mission depth"),
        ("seabed", "kind", "mountain", "seabed.kind"),
        ("waves", "significant_height_m", [0.5, 0.2], "waves.significant_height_m: need 0.0 <= low <= high"),
        ("waves", "components", 0, "waves.components: 0 is outside"),
        ("dvl", "latency_s", [-0.5, -1.5], "dvl.latency_s: need min <= max"),
        ("dvl", "latency_s", [-20.0, 0.0], "dvl.latency_s: -20.0 is outside [-10, 10]"),
        ("dvl", "latency_s", [0.011, 0.019], "dvl.latency_s: the range [0.011, 0.019] holds no multiple"),
        ("dvl", "lever_arm_m", [[-2.0, -1.0], 0.0, "x"], "dvl.lever_arm_m: expected numbers or [min, max]"),
        ("dvl", "axis_noise_mps", [0.0, [0.01, 0.05], -0.1], "dvl.axis_noise_mps[2]: -0.1 is outside"),
    ],
)
def test_config_errors_name_the_key_before_simulating(tmp_path, section, key, value, message):
    cfg = tiny()
    cfg.setdefault(section, {})[key] = value
    out = tmp_path / "x.h5"
    with pytest.raises(ConfigError) as exc:
        datagen.generate(cfg, out, progress=False)
    assert message in str(exc.value)
    assert not out.exists() and not out.with_name("x.h5.partial").exists()


def test_cli_overrides_and_errors(tmp_path, capsys):
    out = tmp_path / "cli.h5"
    rc = generate_main(
        [
            "--preset",
            "quick",
            "--out",
            str(out),
            "--trajectories",
            "2",
            "--duration",
            "10",
            "--set",
            "dvl.loss_probability=0.1",
            "--set",
            "dataset.batch_size=2",
            "--quiet",
        ]
    )
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["trajectories"] == 2 and summary["bytes_per_trajectory"] > 0
    with open_dataset(out) as ds:
        assert ds.config["dvl"]["loss_probability"] == 0.1
    rc = generate_main(["--preset", "quick", "--out", str(tmp_path / "bad.h5"), "--set", "dvl.rate_hz=-1"])
    assert rc == 2 and "dvl.rate_hz" in capsys.readouterr().err
    rc = generate_main(["--preset", "nope", "--out", str(tmp_path / "bad.h5")])
    assert rc == 2 and "unknown preset 'nope'" in capsys.readouterr().err


def test_the_command_line_passes_its_writer(tmp_path, monkeypatch):
    """--writer reaches generate(); auto leaves the choice to it (None: default_writer)."""
    monkeypatch.setenv(genworkers.START_METHOD_ENV, "fork")  # torch may be loaded by other tests
    seen = []
    real = datagen.generate
    monkeypatch.setattr(
        "auvsim.data.generate_cli.generate", lambda *a, **k: (seen.append(k["writer"]), real(*a, **k))[1]
    )
    for choice in ("auto", "inline", "fork"):
        out = tmp_path / f"{choice}.h5"
        args = ["--preset", "quick", "--trajectories", "2", "--duration", "5", "--out", str(out), "--quiet"]
        assert generate_main(args + ["--writer", choice]) == 0
    assert seen == [None, "inline", "fork"]


def test_presets_validate():
    for name in ("paper", "quick", "stress"):
        cfg = validate_config(load_preset(name))
        assert cfg["dataset"]["vehicle"] == "snapir_a18d"
    assert validate_config(load_preset("paper"))["dvl"]["horizontal_noise_mps"] == 0.02


def test_windows_policies_and_labels(reference):
    with open_dataset(reference) as ds:
        w = load_windows(ds, "train", 5, "vdot_b", label_source="stored")
        assert w.X.shape[1:] == (5, 3) and w.y.shape[1] == 3 and len(w.y) > 0
        assert np.isfinite(w.X).all() and w.valid.all()
        tid, ping = w.tid[3], w.ping[3]
        d = ds.load(tid, groups=("dvl",))["dvl"]
        np.testing.assert_array_equal(w.X[3], d["velocity_body_mps"][ping - 4 : ping + 1])
        np.testing.assert_array_equal(w.y[3], d["vdot_b_mps2"][ping])
        wi = load_windows(ds, "train", 5, "a_inertial_b", label_source="stored")
        np.testing.assert_array_equal(wi.y[3], d["a_inertial_b_mps2"][ping])


def test_mask_policy_keeps_windows_with_gaps(tmp_path):
    cfg = tiny()
    cfg["dvl"]["outages"] = [{"start_s": 5.0, "end_s": 8.0}]
    p = tmp_path / "gaps.h5"
    datagen.generate(cfg, p, progress=False)
    with open_dataset(p) as ds:
        drop = load_windows(ds, None, 4, "vdot_b")
        mask = load_windows(ds, None, 4, "vdot_b", invalid="mask")
        assert len(mask.y) > len(drop.y) and not mask.valid.all() and drop.valid.all()
        assert np.isfinite(mask.X[mask.valid]).all() and not np.isfinite(mask.X[~mask.valid]).any()


def test_unknown_preset_lists_dataset_presets_only():
    from auvsim.data.config import ConfigError, load_preset

    with pytest.raises(
        ConfigError,
        match=r"known: \['paper', 'quick', 'snapir_calibrated', 'snapir_coverage', 'snapir_near_surface', 'snapir_wide', 'stress'\]",
    ):
        load_preset("nope")


def test_waves_are_seeded_per_trajectory_and_independent_of_batching(tmp_path):
    cfg = tiny(batch_size=4)
    cfg["waves"] = {"significant_height_m": [0.3, 0.6], "peak_period_s": [4.0, 5.0]}
    together = generate_together_and_apart(cfg, tmp_path, workers_apart=2)
    with h5py.File(together, "r") as f:
        w = json.loads(f["trajectories/000000"].attrs["waves"])
        assert 0.3 <= w["significant_height_m"] <= 0.6 and 4.0 <= w["peak_period_s"] <= 5.0
    # the waves move the vehicles: the heave acceleration differs from the calm run
    datagen.generate(tiny(batch_size=4), tmp_path / "calm.h5", workers=1, progress=False)
    a, c = arrays(together), arrays(tmp_path / "calm.h5")
    key = "trajectories/000000/truth/vdot_b_mps2"
    assert np.abs(a[key][:, 2] - c[key][:, 2]).max() > 1e-3


def test_dvl_error_ranges_are_drawn_per_trajectory_and_independent_of_batching(tmp_path):
    """Latency, lever arm, misalignment, scale and per-axis noise drawn per trajectory from [min, max]:
    recorded in the trajectory's attributes, the latency on the simulation grid, the same whatever
    the batch, and the record obeys measured_at = stamp − latency."""
    cfg = tiny(batch_size=4)
    cfg["dvl"] = {
        "latency_s": [-1.75, -0.5],
        "lever_arm_m": [[-2.0, -1.5], 0.0, [0.1, 0.3]],
        "misalignment_rpy_deg": [0.0, [-0.5, 0.5], [-2.0, 2.0]],
        "scale_factor": [-0.004, 0.004],
        "axis_noise_mps": [[0.0, 0.01], [0.02, 0.04], 0.0],
        "axis_noise_tau_s": 5.0,
    }
    together = generate_together_and_apart(cfg, tmp_path, workers_apart=1)
    lat = []
    with h5py.File(together, "r") as f:
        for tid, g in f["trajectories"].items():
            e = json.loads(g.attrs["dvl_errors"])
            assert -1.75 <= e["latency_s"] <= -0.5 and round(e["latency_s"] / 0.01, 9).is_integer()
            assert -2.0 <= e["lever_arm_m"][0] <= -1.5 and e["lever_arm_m"][1] == 0.0
            assert -2.0 <= e["misalignment_rpy_deg"][2] <= 2.0 and abs(e["scale_factor"]) <= 0.004
            assert 0.02 <= e["axis_noise_mps"][1] <= 0.04
            dv = g["dvl"]
            np.testing.assert_allclose(dv["time_s"][()] - dv["measured_at_s"][()], e["latency_s"], atol=1e-9)
            # pings kept: those whose measured instant lies in the run for every latency of the range
            assert dv["time_s"][-1] == pytest.approx(20.0 - 2.0)
            lat.append(e["latency_s"])
    assert len(set(lat)) == 4  # drawn, not shared


@pytest.mark.parametrize(
    "opts",
    [
        {"compression": "lzf"},
        {"compression": "none"},
        {"compression": "gzip", "compression_level": 6},
        {"float32": True},
    ],
)
def test_storage_options_keep_the_arrays(reference, tmp_path, opts):
    p = tmp_path / "opt.h5"
    datagen.generate(tiny(**opts), p, workers=1, progress=False)
    ref, got = arrays(reference), arrays(p)
    assert set(ref) == set(got)
    with h5py.File(p) as f:
        d = f["trajectories/000000/truth/v_b_mps"]
        want = {"lzf": "lzf", "none": None, "gzip": "gzip"}[opts.get("compression", "gzip")]
        assert d.compression == want
        if want == "gzip":
            assert d.compression_opts == opts.get("compression_level", 1)
        assert f["trajectories/000000/truth/time_s"].dtype == np.float64
        assert f["trajectories/000000/dvl/velocity_dvl_mps"].dtype == np.float64
    for name, a in ref.items():
        b = got[name]
        if (
            opts.get("float32")
            and ("/truth/" in name or "/imu/" in name)
            and a.dtype == np.float64
            and not name.endswith("time_s")
        ):
            assert b.dtype == np.float32, name
            assert np.array_equal(b, a.astype(np.float32), equal_nan=True), name
        else:
            assert b.dtype == a.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), name


def test_unknown_compression_is_named(tmp_path):
    with pytest.raises(ConfigError, match="dataset.compression: 'zstd' is not one of"):
        datagen.generate(tiny(compression="zstd"), tmp_path / "x.h5", progress=False)
    assert not list(tmp_path.iterdir())


def _interrupted_partial(cfg, p, monkeypatch, writer="inline"):
    """A .partial with the first batch (2 trajectories) finished, as a run interrupted at its second
    (writer None: generate's default writer)."""
    real, calls = batches.run_batch, []

    def flaky(cfg, specs):
        calls.append(len(specs))
        if len(calls) == 2:
            raise KeyboardInterrupt("simulated interruption")
        return real(cfg, specs)

    monkeypatch.setattr(batches, "run_batch", flaky)
    with pytest.raises(KeyboardInterrupt):
        datagen.generate(cfg, p, progress=False, writer=writer)
    monkeypatch.setattr(batches, "run_batch", real)
    return p.with_name(p.name + ".partial")


def test_resume_refuses_an_edited_vehicle_file_and_another_format(tmp_path, monkeypatch):
    from auvsim.vehicles.loader import resolve_vehicle_path

    xml = tmp_path / "myauv.xml"
    xml.write_text(resolve_vehicle_path("remus100_fossen").read_text())
    cfg = tiny(vehicle=str(xml))
    partial = _interrupted_partial(cfg, tmp_path / "v.h5", monkeypatch)
    xml.write_text(xml.read_text().replace("</mujoco>", "<!-- edited -->\n</mujoco>"))
    with pytest.raises(ConfigError, match="the vehicle file .*myauv.xml is not the one the run started with"):
        datagen.generate(cfg, tmp_path / "v.h5", resume=True, progress=False)
    with h5py.File(partial, "a") as f:
        f.attrs["format_version"] = 7
    with pytest.raises(ConfigError, match="written in dataset format 7"):
        datagen.generate(cfg, tmp_path / "v.h5", resume=True, progress=False)
    assert partial.exists()  # left as it was for the user


def test_resume_simulates_a_damaged_trajectory_again(reference, tmp_path, monkeypatch, caplog):
    partial = _interrupted_partial(tiny(), tmp_path / "d.h5", monkeypatch)
    with h5py.File(partial, "r") as f:
        d = f["trajectories/000001/truth/v_b_mps"]
        offset, size = d.id.get_chunk_info(0).byte_offset, d.id.get_chunk_info(0).size
    with open(partial, "r+b") as fh:  # damage a few bytes in the middle of a stored chunk
        fh.seek(offset + size // 2)
        fh.write(bytes(b ^ 0xFF for b in fh.read(8))[:8])
    with caplog.at_level("WARNING"):
        summary = datagen.generate(tiny(), tmp_path / "d.h5", resume=True, progress=False)
    assert "trajectory 000001" in caplog.text and "damaged" in caplog.text
    assert summary["resumed_kept"] == 1 and summary["simulated_now"] == 3
    assert_same(arrays(reference), arrays(tmp_path / "d.h5"))


def test_a_stored_configuration_is_typed_and_an_older_one_gets_its_defaults():
    """DatasetConfig.from_stored types what a dataset stores; a configuration written before a section
    existed (no [waves], no [current]) is checked again with the defaults filled in."""
    from auvsim.data.config import DatasetConfig

    stored = validate_config(load_preset("quick"))
    typed = DatasetConfig.from_stored(stored)
    assert typed == build_config(load_preset("quick")) and typed.stored_json == json.dumps(stored, sort_keys=True)
    older = {k: v for k, v in stored.items() if k not in ("waves", "current")}
    again = DatasetConfig.from_stored(older)
    assert again.waves.significant_height_m == (0.0, 0.0) and again.current.tau_s == 600.0
