"""Gzip-compressed HDF5 arrays written chunk by chunk, with DEFLATE from ISA-L.

A stored array passes HDF5's filter pipeline shuffle → deflate → Fletcher-32. Zlib's
DEFLATE at level 1 took most of a generation's writing time; ISA-L's (the `isal`
package) is about ten times faster, for files about 4 % larger, and any zlib inflates
them. So `write_gzip` creates the dataset with exactly those filters (every HDF5
reader decodes it as before) and writes each chunk already encoded
(`write_direct_chunk`): the byte shuffle in numpy, DEFLATE in zlib format by ISA-L
(levels 1–3, its streaming encoder, which runs without the GIL; zlib for 4–9), then
HDF5's Fletcher-32 checksum, stored little-endian. Chunks are whole rows of about
CHUNK_BYTES (64 kB gave 6 % larger files). tests/data/test_chunks.py checks the
encoding against HDF5's own filters.
"""

from __future__ import annotations

import struct
import zlib

import h5py
import numba
import numpy as np

try:
    from isal import isal_zlib
except ImportError:  # pragma: no cover - isal is a dependency; zlib gives the same format, slower
    isal_zlib = None

#: target bytes per chunk (whole rows; h5py's guess gave 10 kB chunks of one column)
CHUNK_BYTES = 256 * 1024


def chunk_shape(shape: tuple, itemsize: int) -> tuple:
    """Whole rows (all trailing axes) per chunk, about CHUNK_BYTES, at most the array's rows."""
    row = int(np.prod(shape[1:], dtype=np.int64)) * itemsize
    rows = max(1, min(int(shape[0]), CHUNK_BYTES // max(row, 1)))
    return (rows,) + tuple(int(s) for s in shape[1:])


@numba.njit(cache=True, nogil=True)
def fletcher32(data) -> int:
    """HDF5's Fletcher-32 checksum (H5_checksum_fletcher32) of a uint8 array: 16-bit big-endian
    words summed in blocks of 360 with 32-bit unsigned arithmetic. Each block's two sums in closed
    form (s1 += Σ w_k, s2 += t·s1 + Σ (t − k) w_k over its t words, in 64 bits, then taken mod 2³²
    as the 32-bit sums wrap): two reductions the compiler vectorises, where the running sum
    s2 += s1 word by word could not be."""
    n = data.size // 2
    s1 = np.int64(0)
    s2 = np.int64(0)
    i = 0
    mask = 0xFFFFFFFF
    while n > 0:
        t = 360 if n > 360 else n
        n -= t
        a = np.int64(0)
        b = np.int64(0)
        for k in range(t):  # b <= 360 * 361 / 2 * 0xFFFF < 2**33: no 64-bit overflow
            w = (np.int64(data[i + 2 * k]) << 8) | np.int64(data[i + 2 * k + 1])
            a += w
            b += (t - k) * w
        s2 = (s2 + t * s1 + b) & mask
        s1 = (s1 + a) & mask
        i += 2 * t
        s1 = (s1 & 0xFFFF) + (s1 >> 16)
        s2 = (s2 & 0xFFFF) + (s2 >> 16)
    if data.size % 2:
        s1 = (s1 + (np.int64(data[data.size - 1]) << 8)) & mask
        s2 = (s2 + s1) & mask
        s1 = (s1 & 0xFFFF) + (s1 >> 16)
        s2 = (s2 & 0xFFFF) + (s2 >> 16)
    s1 = (s1 & 0xFFFF) + (s1 >> 16)
    s2 = (s2 & 0xFFFF) + (s2 >> 16)
    return (s2 << 16) | s1


def _deflate(level: int):
    """DEFLATE in zlib format of a buffer: ISA-L's for levels 1-3 through a compression object, whose
    compress() releases the GIL (isal_zlib.compress holds it), so that a writer thread compresses while
    the simulation steps; zlib for levels 4-9. The streaming encoder's bytes differ from the one-shot
    isal_zlib.compress's for some chunks (format 7); any inflater gives the same data."""
    if isal_zlib is not None and level <= 3:

        def isal(b) -> bytes:
            c = isal_zlib.compressobj(level)
            return c.compress(b) + c.flush()

        return isal
    return lambda b: zlib.compress(b, level)


def encode_chunk(block: np.ndarray, deflate) -> bytes:
    """One full chunk (C-contiguous) through shuffle, deflate (a callable on bytes) and Fletcher-32."""
    raw = block.view(np.uint8).reshape(-1, block.dtype.itemsize)
    packed = deflate(np.ascontiguousarray(raw.T) if raw.shape[1] > 1 else raw)  # a buffer: no bytes copy
    return packed + struct.pack("<I", fletcher32(np.frombuffer(packed, np.uint8)))


def create_gzip(group, name: str, shape: tuple, dtype, level: int = 1):
    """An empty dataset group[name] with gzip `level`, shuffle, Fletcher-32 and whole-row chunks,
    for `write_chunks`."""
    dtype = np.dtype(dtype)
    if dtype.kind not in "biuf" or len(shape) == 0 or shape[0] == 0:
        raise ValueError(f"{name}: a gzip array here is numeric with rows, got {dtype} {shape}")
    return group.create_dataset(
        name,
        shape=shape,
        dtype=dtype,
        chunks=chunk_shape(shape, dtype.itemsize),
        compression="gzip",
        compression_opts=level,
        shuffle=True,
        fletcher32=True,
    )


def encode_chunks(data: np.ndarray, chunks: tuple, level: int) -> list[tuple[tuple, bytes]]:
    """(offset, stored bytes) of every chunk of `data` ([K, ...]) in chunk shape `chunks` at gzip `level`:
    the CPU-heavy part of writing an array, no HDF5 call (write_encoded stores them)."""
    data = np.ascontiguousarray(data)
    deflate = _deflate(level)
    rows = chunks[0]
    zero = (0,) * (data.ndim - 1)
    out = []
    for start in range(0, data.shape[0], rows):
        block = data[start : start + rows]
        if len(block) < rows:  # the edge chunk is stored full size
            full = np.zeros(chunks, data.dtype)
            full[: len(block)] = block
            block = full
        out.append(((start, *zero), encode_chunk(block, deflate)))
    return out


def write_encoded(dsid, encoded: list[tuple[tuple, bytes]]) -> None:
    """Store chunks from encode_chunks in a dataset made by create_gzip (its low-level DatasetID)."""
    for offset, stored in encoded:
        dsid.write_direct_chunk(offset, stored)


def write_chunks(d, data: np.ndarray, chunks: tuple | None = None, level: int | None = None) -> None:
    """Fill a dataset made by create_gzip (an h5py Dataset, or its low-level DatasetID with its chunk
    shape and level given) with `data`, chunk by chunk."""
    if chunks is None:
        chunks, level = d.chunks, d.compression_opts
    dsid = d.id if isinstance(d, h5py.Dataset) else d
    data = np.asarray(data)
    if data.shape != dsid.shape or data.dtype != dsid.dtype:
        raise ValueError(f"an array {data.dtype} {data.shape} does not fit the dataset's {dsid.dtype} {dsid.shape}")
    write_encoded(dsid, encode_chunks(data, chunks, level))


def write_gzip(group, name: str, data: np.ndarray, level: int = 1):
    """Create group[name] from a numeric array ([K, ...], K >= 1), gzip `level` with shuffle and
    Fletcher-32, written by chunks; returns the dataset."""
    data = np.asarray(data)
    d = create_gzip(group, name, data.shape, data.dtype, level)
    write_chunks(d, data)
    return d
