"""Chunks encoded here (auvsim.data.chunks) against HDF5's own filter pipeline.

HDF5 itself is the independent computation: its Fletcher-32 filter checks every chunk on
reading, its deflate filter inflates ours, and for a zlib level its encoding of a chunk
must equal ours byte for byte."""

import h5py
import numpy as np
import pytest

from auvsim.data import chunks


def _hdf5_chunk(tmp_path, data, **filters):
    with h5py.File(tmp_path / "ref.h5", "w") as f:
        d = f.create_dataset("x", data=data, chunks=data.shape, **filters)
        return d.id.read_direct_chunk((0,) * data.ndim)[1]


@pytest.mark.parametrize("nbytes", [1, 2, 3, 719, 720, 721, 5001, 262145])
@pytest.mark.parametrize("fill", ["random", "ones"])
def test_fletcher32_equals_hdf5s(tmp_path, nbytes, fill):
    """Odd lengths, block edges (360 words) and all-0xff bytes (32-bit wrap-around) included."""
    rng = np.random.default_rng(nbytes)
    data = rng.integers(0, 256, nbytes, dtype=np.uint8) if fill == "random" else np.full(nbytes, 255, np.uint8)
    stored = _hdf5_chunk(tmp_path, data, fletcher32=True)
    assert stored[:-4] == data.tobytes()
    assert int.from_bytes(stored[-4:], "little") == chunks.fletcher32(data)


def test_a_zlib_level_encodes_chunks_byte_for_byte_as_hdf5(tmp_path):
    data = np.random.default_rng(0).normal(size=(500, 3)).cumsum(axis=0)
    ref = _hdf5_chunk(tmp_path, data, compression="gzip", compression_opts=4, shuffle=True, fletcher32=True)
    assert chunks.encode_chunk(data, chunks._deflate(4)) == ref


CASES = [
    np.random.default_rng(1).normal(size=(30001, 3)).cumsum(axis=0),  # an edge chunk, padded
    np.random.default_rng(2).normal(size=(2048, 4)).astype(np.float32),
    np.arange(70001, dtype=np.int64),
    np.random.default_rng(3).integers(0, 2, (333, 4)).astype(np.uint8),
    np.random.default_rng(4).normal(size=(1, 6)),
]


@pytest.mark.parametrize("data", CASES, ids=lambda a: f"{a.dtype}{a.shape}")
@pytest.mark.parametrize("level", [1, 3, 6])
def test_write_gzip_reads_back_exactly_with_hdf5s_filters(tmp_path, data, level):
    with h5py.File(tmp_path / "x.h5", "w") as f:
        d = chunks.write_gzip(f, "x", data, level)
        assert (d.compression, d.compression_opts, d.shuffle, d.fletcher32) == ("gzip", level, True, True)
        assert d.chunks[1:] == data.shape[1:] and d.id.get_num_chunks() == -(-len(data) // d.chunks[0])
        stored = d.id.get_storage_size()
    with h5py.File(tmp_path / "x.h5", "r") as f:
        back = f["x"][()]
    assert back.dtype == data.dtype
    np.testing.assert_array_equal(back, data)
    if data.dtype == np.int64:  # a ramp: shuffle and deflate shrink it to a few percent
        assert stored < 0.05 * data.nbytes


def test_a_corrupted_chunk_fails_its_checksum(tmp_path):
    data = CASES[0]
    with h5py.File(tmp_path / "x.h5", "w") as f:
        d = chunks.write_gzip(f, "x", data)
        offset = d.id.get_chunk_info(0).byte_offset
    raw = bytearray((tmp_path / "x.h5").read_bytes())
    raw[offset + 100] ^= 0xFF
    (tmp_path / "x.h5").write_bytes(bytes(raw))
    with h5py.File(tmp_path / "x.h5", "r") as f:
        with pytest.raises(OSError):
            f["x"][:100]


def test_write_gzip_refuses_what_it_cannot_chunk(tmp_path):
    with h5py.File(tmp_path / "x.h5", "w") as f:
        with pytest.raises(ValueError, match="numeric with rows"):
            chunks.write_gzip(f, "s", np.array(["a", "b"]))
        with pytest.raises(ValueError, match="numeric with rows"):
            chunks.write_gzip(f, "e", np.zeros((0, 3)))
        d = chunks.create_gzip(f, "x", (10, 3), np.float64)
        for wrong in (np.zeros((10, 4)), np.zeros((9, 3)), np.zeros((10, 3), np.float32)):
            with pytest.raises(ValueError, match="does not fit"):
                chunks.write_chunks(d, wrong)


LAYOUTS = ["contiguous", "a column of a batch", "one value per row", "an edge chunk", "an edge chunk of a column"]
LAYOUTS += ["int64 column", "bytes", "big-endian"]


@pytest.mark.parametrize("layout", LAYOUTS)
def test_chunks_of_any_layout_encode_byte_for_byte_as_hdf5(tmp_path, layout):
    """encode_chunks of a contiguous array, of a strided slice like a trajectory's v[:, i] of a batch's
    [K, N, 3] or [K, N], of padded edge chunks, of 8-byte integers, of bytes and of big-endian
    floats: the stored chunks are HDF5's own, byte for byte
    (zlib level 4: HDF5 deflates the same way)."""
    rng = np.random.default_rng(7)
    batch = rng.normal(size=(600, 5, 3)).cumsum(axis=0)
    data = {
        "contiguous": batch[:, 1].copy(),
        "a column of a batch": batch[:, 1],
        "one value per row": batch[:, 2, 1],
        "an edge chunk": rng.normal(size=(601, 2)).astype(np.float32),
        "an edge chunk of a column": batch[:, 3],
        "int64 column": rng.integers(-(2**62), 2**62, (600, 5, 2))[:, 4],
        "bytes": rng.integers(0, 256, (600, 4)).astype(np.uint8),
        "big-endian": batch[:, 0].astype(">f8"),
    }[layout]
    shape = (256,) + data.shape[1:] if layout.startswith("an edge chunk") else data.shape
    with h5py.File(tmp_path / "ref.h5", "w") as f:
        d = f.create_dataset(
            "x", data=data, chunks=shape, compression="gzip", compression_opts=4, shuffle=True, fletcher32=True
        )
        ref = [d.id.read_direct_chunk((s,) + (0,) * (data.ndim - 1))[1] for s in range(0, len(data), shape[0])]
    ours = chunks.encode_chunks(data, shape, 4)
    assert [o for o, _ in ours] == [(s,) + (0,) * (data.ndim - 1) for s in range(0, len(data), shape[0])]
    assert [b for _, b in ours] == ref
