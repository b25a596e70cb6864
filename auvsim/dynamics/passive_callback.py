"""MuJoCo's passive-force callback as compiled code (a numba cfunc), so no Python runs at RK4's stages.

MuJoCo calls one process-global callback, `mjcb_passive(m, d)`, at every evaluation of
the dynamics (four per RK4 step). A Python callable costs a trip through the
bindings each time; a C function pointer does not. The cfunc below reads, from one
process-wide table of addresses, which MjData it serves and where that World's
arrays live (MjData's qpos, qvel, act, qfrc_passive and the World's own water,
wrench, parameter and output buffers, all of fixed address for the World's life),
and calls the same compiled kernel (auvsim.dynamics.kernel.forcing) on them. A call
for any other MjData does nothing.

The table's address is compiled into the function. Where Linux maps the table at
the same fixed address in every process (FIXED_TABLE_ADDRESS), the function is cached
on disk like the other kernels; elsewhere it is compiled once per process (a fresh
process's first World and step took 1.55 s compiled against 0.4 s cached, measured once
by hand). World.step installs its row of the table, then the callback; results are
bit-identical to the Python callback's (tests/dynamics/test_passive_callback.py).
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections import namedtuple

import mujoco
import numba
import numpy as np
from numba import carray, types
from numba.extending import intrinsic

from auvsim import jitcache
from auvsim.dynamics.kernel import forcing

#: forcing's input arrays, in its order (kernel.forcing): MuJoCo's qpos [7N], qvel [6N], act [3N];
#: water velocity NED [N, 3] m/s; extra wrench FRD [N, 6]; the seven arrays of kernel.kernel_params
#: (params, strips, d_lin, d_quad, M_rb, M_a, M_inv, munk); qfrc_passive [6N], which it adds to
ForcingArrays = namedtuple(
    "ForcingArrays", "qpos qvel act water wrench params strips d_lin d_quad M_rb M_a M_inv munk qfrc"
)
#: forcing's outputs, in its order: ν̇ [N, 6] (body FRD), C_nb [N, 3, 3], v_b, w_b, v_c_b [N, 3]
Captured = namedtuple("Captured", "nu_dot C_nb v_b w_b v_c_b")

# table layout: flags and sizes, then one address per array of ForcingArrays, of the captured
# outputs (the stage World.advance and request_capture ask for) and of the scratch outputs (the others)
ENABLED, DATA, N, NS, NP, CAPTURE = range(6)
QPOS, QVEL, ACT, WATER, WRENCH, PARAMS, STRIPS, DLIN, DQUAD, MRB, MA, MINV, MUNK, QFRC = range(
    6, 6 + len(ForcingArrays._fields)
)
OUT = QFRC + 1
SCRATCH = OUT + len(Captured._fields)
SIZE = SCRATCH + len(Captured._fields)

#: where the table is mapped when Linux allows (mmap with MAP_FIXED_NOREPLACE, which never replaces a
#: mapping): the same address in every process, so the compiled callback, whose code holds the address,
#: is cached on disk like the other kernels instead of compiled in each process (about 1.1 s, paid by
#: every generate.py run and every spawned worker; measured once by hand); a page far below the 47-
#: and 39-bit address spaces' tops where Linux places libraries and mappings, and above the
#: executable and heap of a 64-bit process
FIXED_TABLE_ADDRESS = 0x5A00000000
_PAGE = 4096


def _map_fixed_table() -> np.ndarray | None:
    """SIZE int64 at FIXED_TABLE_ADDRESS (zeros, never unmapped), or None where that cannot be had
    (not Linux, no mmap, the address taken, or a kernel older than 4.17 that maps elsewhere)."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        mmap, munmap = libc.mmap, libc.munmap
    except (OSError, AttributeError):
        return None
    mmap.restype = ctypes.c_void_p
    mmap.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_long]
    munmap.argtypes = [ctypes.c_void_p, ctypes.c_size_t]
    prot_rw, map_private_anonymous, map_fixed_noreplace = 0x1 | 0x2, 0x02 | 0x20, 0x100000
    addr = mmap(FIXED_TABLE_ADDRESS, _PAGE, prot_rw, map_private_anonymous | map_fixed_noreplace, -1, 0)
    if addr != FIXED_TABLE_ADDRESS:
        if addr is not None and addr != ctypes.c_void_p(-1).value:  # mapped elsewhere: give it back
            munmap(addr, _PAGE)
        return None
    return np.frombuffer((ctypes.c_int64 * SIZE).from_address(addr), np.int64)


#: the process's table (int64); the compiled callback reads it through its address
_FIXED = _map_fixed_table()
TABLE = _FIXED if _FIXED is not None else np.zeros(SIZE, np.int64)
CACHED = _FIXED is not None  # whether the compiled callback is cached on disk (else compiled here)


def _pointer_intrinsic(item):
    """An intrinsic turning an int64 address into a pointer to `item` (a numba type)."""

    @intrinsic
    def to_pointer(typingctx, address):
        sig = types.CPointer(item)(types.int64)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(types.CPointer(item)))

        return sig, codegen

    return to_pointer


_f64 = _pointer_intrinsic(types.float64)  # address -> float64 pointer
_i64 = _pointer_intrinsic(types.int64)  # address -> int64 pointer


@intrinsic
def _address(typingctx, pointer):
    """void pointer -> int64 address."""
    sig = types.int64(types.voidptr)

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], context.get_value_type(types.int64))

    return sig, codegen


def _compile():
    table_address = TABLE.ctypes.data
    try:  # numba keys a cached cfunc on its own file and its closure's values: the digest of the files
        # forcing inlines (jitcache, as for the njit kernels) is one of them, so an edit recompiles it
        stamp, cache = jitcache.source_stamp(forcing), CACHED  # >= 0: the test below never returns
    except OSError:  # no source to digest (an install without .py files): compiled here, not cached
        stamp, cache = 0, False

    @numba.cfunc(types.void(types.voidptr, types.voidptr), cache=cache)
    def passive(m, d):
        tab = carray(_i64(table_address), SIZE)
        if tab[ENABLED] == 0 or _address(d) != tab[DATA] or stamp < 0:
            return
        n, ns = tab[N], tab[NS]
        o = OUT if tab[CAPTURE] != 0 else SCRATCH
        tab[CAPTURE] = 0
        forcing(
            carray(_f64(tab[QPOS]), 7 * n),
            carray(_f64(tab[QVEL]), 6 * n),
            carray(_f64(tab[ACT]), 3 * n),
            carray(_f64(tab[WATER]), (n, 3)),
            carray(_f64(tab[WRENCH]), (n, 6)),
            carray(_f64(tab[PARAMS]), tab[NP]),
            carray(_f64(tab[STRIPS]), ns),
            carray(_f64(tab[DLIN]), 6),
            carray(_f64(tab[DQUAD]), 6),
            carray(_f64(tab[MRB]), (6, 6)),
            carray(_f64(tab[MA]), (6, 6)),
            carray(_f64(tab[MINV]), (6, 6)),
            carray(_f64(tab[MUNK]), (6, 6)),
            carray(_f64(tab[QFRC]), 6 * n),
            carray(_f64(tab[o]), (n, 6)),
            carray(_f64(tab[o + 1]), (n, 3, 3)),
            carray(_f64(tab[o + 2]), (n, 3)),
            carray(_f64(tab[o + 3]), (n, 3)),
            carray(_f64(tab[o + 4]), (n, 3)),
        )

    return passive


_CFUNC = None


def compiled_callback():
    """The cfunc (compiled on first use in this process)."""
    global _CFUNC
    if _CFUNC is None:
        _CFUNC = _compile()
    return _CFUNC


def table_row(data, n, arrays: ForcingArrays, outputs: Captured, scratch: Captured, enabled=True) -> np.ndarray:
    """A World's row of the table: forcing's inputs, and its captured and scratch outputs. Every
    array must be C-contiguous float64 and outlive the row (the caller keeps them)."""
    arrays, outputs, scratch = ForcingArrays(*arrays), Captured(*outputs), Captured(*scratch)
    row = np.zeros(SIZE, np.int64)
    for a in (*arrays, *outputs, *scratch):
        if a.dtype != np.float64 or not a.flags.c_contiguous:
            raise ValueError("the compiled callback needs C-contiguous float64 arrays")
    row[ENABLED], row[DATA], row[N] = int(enabled), data._address, n
    row[NS], row[NP] = arrays.strips.shape[0], arrays.params.shape[0]
    row[QPOS:OUT] = [a.ctypes.data for a in arrays]
    row[OUT:SCRATCH] = [a.ctypes.data for a in outputs]
    row[SCRATCH:SIZE] = [a.ctypes.data for a in scratch]
    return row


_owner = {"thread": None, "depth": 0}  # the thread the table serves, and how deep its blocks nest


@contextlib.contextmanager
def installed(row: np.ndarray):
    """Serve the World whose row this is while the block runs; restore the previous callback and
    table after (so a World stepped inside another's block leaves the outer one served). One thread
    at a time: another thread's block is refused (the table holds one World; World(callback="python")
    serves several threads)."""
    me = threading.get_ident()
    if _owner["depth"] and _owner["thread"] != me:
        raise RuntimeError(
            "the compiled passive-force callback is serving a World in another thread; step Worlds from "
            "several threads with World(callback='python')"
        )
    cf = compiled_callback()
    previous, previous_row = mujoco.get_mjcb_passive(), TABLE.copy()
    TABLE[:] = row
    mujoco.set_mjcb_passive(cf.ctypes)
    _owner["thread"], _owner["depth"] = me, _owner["depth"] + 1
    try:
        yield
    finally:
        _owner["depth"] -= 1
        mujoco.set_mjcb_passive(previous)
        TABLE[:] = previous_row


def request_capture() -> None:
    """The next evaluation writes the outputs (the others write the scratch arrays)."""
    TABLE[CAPTURE] = 1
