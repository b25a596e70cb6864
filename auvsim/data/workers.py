"""Generation on several local processes or a Dask cluster (generate's `workers`, `scheduler`).

Local workers each simulate whole batches and write them into the shared .partial file
themselves, in line (writers.Writer), holding one lock they share, so that nothing is copied
twice and the parent does no per-trajectory work. A Dask cluster's batches are finished there
and come back here to be stored. Both give the bytes of one process (batches.plan).
"""

from __future__ import annotations

import os
import sys
import threading
import time

from auvsim.data import batches
from auvsim.data.config import ConfigError, DatasetConfig
from auvsim.data.writers import DatasetFile, Writer, leave

#: environment variable that sets how local workers start: fork or spawn
START_METHOD_ENV = "AUVSIM_START_METHOD"

#: in a local worker process: the lock of the output file the workers share (set by
#: _worker_init), and this process's own, held while it writes (its watchdog waits for it)
_WRITE_LOCK = None
_WRITING = threading.Lock()


def process_context():
    """How local workers (and a forking writer's children) start. Forked on Linux when this process
    runs no other Python thread and has not loaded torch (whose thread pools are not fork-safe),
    else spawned; AUVSIM_START_METHOD=fork|spawn overrides. A forked child starts with this
    process's imports and loaded numba caches; a spawned one first starts an interpreter and
    imports the generator (docs/benchmarks.md times both). The native threads numpy's and scipy's
    OpenBLAS start at import are fork-safe (OpenBLAS resets its pool in the child). Both ways
    compute the same bytes."""
    import multiprocessing as mp

    method = os.environ.get(START_METHOD_ENV, "").strip()
    if method not in ("", "fork", "spawn"):
        raise ConfigError(f"{START_METHOD_ENV}={method!r}: use fork or spawn")
    if not method:
        alone = threading.active_count() == 1 and "torch" not in sys.modules
        method = "fork" if sys.platform.startswith("linux") and alone else "spawn"
    return mp.get_context(method)


def run_local_workers(cfg: DatasetConfig, todo: list, workers: int, path: str, written) -> None:
    """Simulate the batches `todo` (lists of TrajectorySpec) on `workers` processes, each writing
    its own into the dataset at `path` (closed in this process meanwhile); written(): once per
    stored trajectory. On an error or Ctrl-C the batches not started are cancelled and the ones
    being written are finished first, so the file holds whole trajectories."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = process_context()
    lock = ctx.Lock()
    pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker_init, initargs=(os.getpid(), lock))
    try:
        futures = [pool.submit(simulate_and_write, cfg, b, path) for b in todo]
        for fut in as_completed(futures):
            for _ in fut.result():
                written()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def simulate_and_write(cfg: DatasetConfig, specs: list, path: str) -> list[int]:
    """A local worker's task: simulate a batch and store it into the dataset at `path` under the
    workers' lock (compressed before it takes the lock); returns the trajectory indices written."""
    batch = batches.run_batch(cfg, specs)
    writer = Writer(DatasetFile.closed(path), cfg, {s.index: s for s in specs}, lock=_held(_WRITING, _WRITE_LOCK))
    with writer:
        writer.submit(batch)
    return [s.index for s in specs]


def run_on_cluster(client, cfg: DatasetConfig, todo: list, writer: Writer) -> None:
    """Simulate and finish the batches on a Dask cluster; each is stored here as it comes back."""
    from distributed import as_completed

    futures = [client.submit(batches.simulate_batch, cfg, b, pure=False) for b in todo]
    for fut in as_completed(futures):
        writer.store(fut.result())


class _held:
    """Several locks held as one, in order (reusable)."""

    def __init__(self, *locks):
        self.locks = locks

    def __enter__(self):
        for i, lock in enumerate(self.locks):
            try:
                lock.acquire()
            except BaseException:
                for held in reversed(self.locks[:i]):
                    held.release()
                raise

    def __exit__(self, *exc):
        for lock in reversed(self.locks):
            lock.release()


def _worker_init(parent_pid: int, lock) -> None:
    """A local worker's initialiser: the file's lock, a watchdog that ends the worker with its parent,
    and an exit without interpreter teardown (after its last task its files are closed and its
    results sent: the pool's result queue writes synchronously)."""
    import atexit

    global _WRITE_LOCK
    _WRITE_LOCK = lock
    _exit_with_parent(parent_pid, guard=_WRITING)
    atexit.register(leave, 0)


def _exit_with_parent(parent_pid: int, period_s: float = 1.0, guard: threading.Lock | None = None) -> None:
    """A daemon thread that ends this worker once its parent is gone (kill -9 of generate would
    otherwise leave the workers simulating for minutes); never in the middle of a write: it waits
    for `guard` (the lock this worker holds while it writes), at most a minute."""

    def watch():
        while True:
            time.sleep(period_s)
            if os.getppid() != parent_pid:
                if guard is not None:
                    guard.acquire(timeout=60.0)
                os._exit(3)

    threading.Thread(target=watch, daemon=True).start()
