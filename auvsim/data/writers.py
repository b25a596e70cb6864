"""How generation writes its batches: one Writer, the executor and the lock its only choices.

A Writer takes a run's simulated batches one at a time (submit), finishes each (RanBatch.finish:
the sensors' pings and noise, the truth's derived fields), compresses it and stores its
trajectories (store.write_records); leaving it (a context manager) waits for the last. What varies is where that runs:

    inline   here, right after the batch's simulation
    thread   in a thread, while the next batch is simulated (the compiled stepping releases the GIL)
    fork     in a child forked after each batch: it finds the batch in its copy of this process's
             memory (nothing is pickled) and runs under its own GIL; where this process may fork

and which lock guards the file: none in one process; local worker processes (data/workers.py)
each write their own batches in line under the lock they share, and a Dask cluster's finished
batches are stored here in line (store()). One batch is in flight at a time: submit waits for the
one before and raises its error. Nothing overlaps the last batch's writing, so a thread or fork
writer gets the last batch finished here (while the one before is written), stores its first
LAST_BATCH_SHARE of trajectories while this process compresses the rest, and the rest is stored
here after it. A batch in flight when the simulation fails or is interrupted is written whole first, so
the file holds whole trajectories only. docs/benchmarks.md measures the executors.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from auvsim import console
from auvsim.data.schema import open_for_writing
from auvsim.data.store import encode_ahead, write_records

if TYPE_CHECKING:
    from auvsim.data.config import DatasetConfig

#: the executors a one-worker run may choose (generate's `writer`)
EXECUTORS = ("inline", "thread", "fork")

#: the share of the last batch's trajectories that a writer beside the simulation stores while this
#: process compresses the others (then stores them): nothing else is left to overlap. Per 20 x 100 s
#: batch, timed once here (2 cores): finishing 0.3 s, compressing c = 0.35 s, HDF5 calls h = 0.25 s;
#: both sides end together at c / (2c + h) = 0.37
LAST_BATCH_SHARE = 0.4

#: Python's thread switch interval [s] while a writer thread runs beside the simulation: after
#: each compiled run between controller steps the simulation waits for the GIL the writer holds;
#: 5 ms (Python's default) bounds that wait, 1 ms shortens it (5 % less wall time over six
#: alternating pairs of 6 x 20 x 100 s runs: a one-off measurement on a noisy host)
WRITER_SWITCH_INTERVAL_S = 0.001


class WriteFailed(OSError):
    """A batch could not be written (its writer's error in the message)."""


class DatasetFile:
    """The .partial file being filled. `f` is its open h5py.File, or None while it is lent to other
    processes that write into it (forked children, local workers): an HDF5 file has one writer at a
    time, so this process closes it meanwhile and reopens it after them."""

    def __init__(self, path: str | Path, mode: str | None = "a"):
        self.path = Path(path)
        self.f = open_for_writing(self.path, mode) if mode else None

    @classmethod
    def closed(cls, path: str | Path) -> "DatasetFile":
        """A file this process opens only while it writes into it (a local worker's, a forked child's)."""
        return cls(path, None)

    @contextlib.contextmanager
    def lent(self):
        """Closed here for the block (its path given to those who write meanwhile), reopened after."""
        self.f.flush()
        self.f.close()
        self.f = None
        try:
            yield str(self.path)
        finally:
            self.f = open_for_writing(self.path, "a")

    @contextlib.contextmanager
    def writing(self):
        """The open file to write a batch into: flushed after it (the unit an interrupted run loses);
        a closed one is opened for the block (closing flushes)."""
        if self.f is not None:
            yield self.f
            self.f.flush()
            return
        with open_for_writing(self.path, "a") as f:
            yield f

    def close(self):
        if self.f is not None:
            self.f.close()
            self.f = None

    def complete(self, n_trajectories: int, out: str | Path) -> None:
        """Mark the filled file complete (n_trajectories, complete), close it and rename it to `out`
        (atomic: a reader finds the whole file or none)."""
        self.f.attrs["n_trajectories"] = n_trajectories
        self.f.attrs["complete"] = True
        self.close()
        os.replace(self.path, out)


class Writer:
    """Finishes, compresses and stores simulated batches into `file` (a DatasetFile) through one
    executor (EXECUTORS), one batch in flight at a time (see the module doc). by_index: the
    TrajectorySpec of each trajectory index; written(): called once per stored trajectory (a
    progress bar's update); lock: held while the file is written, the batch compressed beforehand
    (local workers sharing one file). Used as a context manager: leaving it with an error waits
    for the batch in flight, without raising the writer's error over it."""

    def __init__(
        self, file: DatasetFile, cfg: DatasetConfig, by_index: dict, executor: str = "inline", written=None, lock=None
    ):
        if executor not in EXECUTORS:
            raise ValueError(f"writer: executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
        self.file, self.cfg, self.by_index = file, cfg, by_index
        self.written = written or (lambda: None)
        self.lock = lock
        self.executor = {"inline": _Inline, "thread": _Thread, "fork": _Fork}[executor](self)

    def submit(self, batch, last: bool = False) -> None:
        """Write a simulated batch (a RanBatch; `last`: no batch follows it): after the one before."""
        if last and self.executor.beside:
            records = batch.finish()  # here, while the batch before is written
            del batch
            m = int(round(LAST_BATCH_SHARE * len(records)))
            self.executor.wait()
            if m:
                self.executor.start_records(records[:m])
            rest = records[m:]
            del records
            encoded = encode_ahead(rest, self.cfg)  # while the executor stores the first share
            self.executor.wait()
            self.store(rest, encoded)
            return
        self.executor.wait()
        self.executor.start(batch)

    def store(self, records: list, encoded: list | None = None) -> None:
        """Store finished records [(index, groups)] here, now (encoded: encode_ahead's chunks)."""
        self._store(records, encoded, self.written)

    def __enter__(self):
        self.executor.open()
        return self

    def __exit__(self, kind, exc, tb):
        try:
            self.executor.wait(raise_error=kind is None)
        finally:
            self.executor.close()

    def _finish_and_store(self, batch, written) -> None:
        """Finish a RanBatch and store its records; or store records already finished (a list)."""
        records = batch if isinstance(batch, list) else batch.finish()
        del batch
        self._store(records, None, written)

    def _store(self, records, encoded, written) -> None:
        if self.lock is not None and encoded is None:
            encoded = encode_ahead(records, self.cfg)  # compressed first: the lock is held for HDF5 calls only
        with self.lock if self.lock is not None else contextlib.nullcontext(), self.file.writing() as f:
            write_records(f, records, self.by_index, self.cfg, encoded, written=written)


class _Inline:
    #: whether batches are written beside the simulation (then the last one is stored here)
    beside = False

    def __init__(self, writer: Writer):
        self.writer = writer

    def open(self):
        pass

    def start(self, batch):
        """Finish and store a RanBatch, or store a list of finished records."""
        self.writer._finish_and_store(batch, self.writer.written)

    def start_records(self, records: list):
        self.start(records)

    def wait(self, raise_error: bool = True):
        pass

    def close(self):
        pass


class _Thread(_Inline):
    """A thread finishes and stores each batch; the file is touched by that thread only, until the
    last batch (stored here once the thread is done)."""

    beside = True

    def open(self):
        from concurrent.futures import ThreadPoolExecutor

        self.pool = ThreadPoolExecutor(1, thread_name_prefix="auvsim-writer")
        self.pending = None
        self.interval = sys.getswitchinterval()
        sys.setswitchinterval(min(self.interval, WRITER_SWITCH_INTERVAL_S))

    def start(self, batch):
        self.pending = self.pool.submit(self.writer._finish_and_store, batch, self.writer.written)

    def wait(self, raise_error: bool = True):
        pending, self.pending = self.pending, None
        if pending is None:
            return
        try:
            pending.result()
        except BaseException:
            if raise_error:
                raise

    def close(self):
        self.pool.shutdown(wait=True)
        sys.setswitchinterval(self.interval)


class _Fork(_Inline):
    """A child forked per batch finishes and stores it into the file, which this process holds
    closed meanwhile (lent); the progress counts the child's trajectories once it is done."""

    beside = True

    def open(self):
        self.child = None
        self.lending = contextlib.ExitStack()
        if self.writer.file.f is not None:
            self.lending.enter_context(self.writer.file.lent())

    def start(self, batch):
        self.child = _BatchChild(self.writer, batch)

    def wait(self, raise_error: bool = True):
        child, self.child = self.child, None
        if child is not None:
            child.join(raise_error)

    def close(self):
        self.lending.close()  # the file is this process's again


class _BatchChild:
    """A forked child that finishes one batch (or takes finished records), stores it and exits.
    join() waits for it (a Ctrl-C meanwhile is raised after it), counts its trajectories and raises
    WriteFailed with its error."""

    def __init__(self, writer: Writer, batch):
        import multiprocessing as mp

        ctx = mp.get_context("fork")
        self.writer = writer
        self.answer, child_end = ctx.Pipe(duplex=False)
        self.n = len(batch) if isinstance(batch, list) else len(batch.specs)
        self.proc = ctx.Process(target=self._life, args=(batch, child_end), name="auvsim-batch")
        with console.stop_signals_held():  # a Ctrl-C or SIGTERM during the fork is raised after it
            self.proc.start()
        child_end.close()

    def _life(self, batch, answer) -> None:
        """In the child: store the batch (each trajectory's `complete` attribute last; closing the file
        flushes it), answer "done", or the error that stopped it."""
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and waits for this batch
        console.release_stop_signals()  # held by the fork
        try:
            self.writer._finish_and_store(batch, None)
            del batch
            answer.send("done")
        except BaseException as exc:  # noqa: BLE001 - reported to the parent, which raises it
            try:
                answer.send(f"{type(exc).__name__}: {exc}"[:2000])  # fits the pipe: sent without the parent reading
            except OSError:
                pass
            leave(1)
        leave(0)

    def join(self, raise_error: bool = True) -> None:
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
                self.writer.written()
        if interrupted is not None:
            raise interrupted
        if message != "done" and raise_error:
            why = message or f"it ended unexpectedly (exit code {self.proc.exitcode})"
            raise WriteFailed(f"the batch writer failed: {why}")


def leave(code: int) -> None:
    """End this (child or worker) process at once, its output streams flushed: no interpreter
    teardown (numba's, MuJoCo's and h5py's modules: about 0.2 s its parent would wait for)."""
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            stream.flush()
    os._exit(code)
