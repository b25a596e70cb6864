"""Dataset generation: plan the trajectories of a configuration, simulate them in batches, write HDF5.

The trajectories and their simulation are auvsim/data/batches.py; how a batch is written,
auvsim/data/writers.py (one Writer: inline, a thread or a forked child); several local workers or a
Dask cluster, auvsim/data/workers.py; how a trajectory is stored, auvsim/data/store.py. Output is
written to FILE.partial and renamed to FILE only when complete; each trajectory group gets its
`complete` attribute last, so `resume` keeps finished trajectories and drops a half-written one.
The format is docs/FORMAT.md. Storage options: dataset.compression (gzip level
dataset.compression_level, its chunks deflated by ISA-L, auvsim/data/chunks.py; lzf; none) and
dataset.float32 (docs/benchmarks.md measures them).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from auvsim import console
from auvsim.data import batches
from auvsim.data import workers as local_workers
from auvsim.data.config import ConfigError, DatasetConfig, build_config
from auvsim.data.plan import check_disk_space, check_memory, check_output_path
from auvsim.data.resume import keep_verified, stamp_partial
from auvsim.data.schema import write_root_attributes
from auvsim.data.writers import EXECUTORS, DatasetFile, WriteFailed, Writer
from auvsim.dynamics.world import SimulationDiverged
from auvsim.sensors.common import SensorConfigError

#: how a one-worker run writes its batches (generate's `writer`; writers.py)
WRITERS = EXECUTORS


def default_writer(n_batches: int) -> str:
    """generate's writer when none is given: with several batches and more than one CPU, "fork" where
    this process may fork (workers.process_context), else "thread"; "inline" when there is no next
    batch to simulate while one is written, or no second CPU to write it on."""
    if n_batches < 2 or (os.cpu_count() or 1) < 2:
        return "inline"
    return "fork" if local_workers.process_context().get_start_method() == "fork" else "thread"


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


def _batches(specs: list, size: int) -> list[list]:
    return [specs[i : i + size] for i in range(0, len(specs), size)]


def generate(
    cfg: dict | DatasetConfig,
    out: str | Path,
    workers: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    writer: str | None = None,
) -> dict:
    """Generate the dataset of a configuration into `out`; returns a summary dict. writer (one
    worker, writers.py): "fork" finishes, compresses and writes batch b in a forked child while
    batch b + 1 is simulated, "thread" does it in a thread, "inline" after each batch; None:
    default_writer. Several local workers write their batches into the file themselves, one at a
    time; a Dask cluster's (scheduler) are written here as they come back."""
    if writer not in (None, *WRITERS):
        raise ConfigError(f"writer must be one of {', '.join(WRITERS)}, got {writer!r}")
    if writer == "fork" and local_workers.process_context().get_start_method() != "fork":
        env = local_workers.START_METHOD_ENV
        told = os.environ.get(env, "").strip() == "spawn"
        why = f"{env}=spawn" if told else "it is not on Linux, runs another Python thread or has loaded torch"
        raise ConfigError(
            f"writer fork: this process may not fork ({why}); use the thread writer, or set {env}=fork to fork anyway"
        )
    if not isinstance(cfg, DatasetConfig):  # a DatasetConfig was checked when it was built
        cfg = build_config(cfg)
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
    specs = batches.plan(cfg)
    out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    mode = "a" if (resume and tmp.exists()) else "w"
    try:
        output = DatasetFile(tmp, mode)
    except OSError as exc:
        if mode == "a":
            raise ConfigError(f"{tmp}: cannot be opened to resume ({exc}); delete it to start over") from None
        raise ConfigError(f"{tmp}: cannot be created ({exc})") from None
    try:
        done = _fill(output, mode, cfg, specs, workers, client, progress, writer)
        output.complete(len(specs), out)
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


def _fill(output: DatasetFile, mode, cfg, specs, workers, client, progress, writer=None) -> set:
    """Write the missing trajectories of `specs` into the open file; returns the indices that were
    already complete."""
    f = output.f
    if mode == "a":
        keep_verified(f, cfg.stored_json, cfg.dataset.vehicle)  # config, vehicle file, format, checksums
    else:
        write_root_attributes(
            f, cfg.stored_json, cfg.dataset.seed, {s.index: s.split for s in specs}, "vdot_b,a_inertial_b"
        )
        stamp_partial(f, cfg.dataset.vehicle)
        f.create_group("trajectories")
    done = {int(k) for k in f["trajectories"]}
    todo = [s for s in specs if s.index not in done]
    bar = _Progress(len(specs), len(done), cfg.dataset.duration_s, enabled=progress)
    by_index = {s.index: s for s in specs}
    todo = _batches(todo, cfg.dataset.batch_size)
    if workers > 1 and client is None:
        with output.lent() as path:  # the workers write into it, one at a time
            local_workers.run_local_workers(cfg, todo, workers, path, bar.update)
    elif client is not None:
        with Writer(output, cfg, by_index, "inline", bar.update) as w:
            local_workers.run_on_cluster(client, cfg, todo, w)
    else:
        with Writer(output, cfg, by_index, writer or default_writer(len(todo)), bar.update) as w:
            for j, b in enumerate(todo):
                w.submit(batches.run_batch(cfg, b), last=j == len(todo) - 1)
    bar.close()
    return done


def _summary(out, specs, done, cfg, wall) -> dict:
    """What generate() did: `done` are the indices that were complete before this run."""
    nbytes = out.stat().st_size
    todo = [s for s in specs if s.index not in done]
    sim_s = len(todo) * cfg.dataset.duration_s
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
