"""MuJoCo's passive-force callback as compiled code (a numba cfunc), so no Python runs at RK4's stages.

MuJoCo calls one process-global callback, `mjcb_passive(m, d)`, at every evaluation of
the dynamics (four per RK4 step). A Python callable costs a trip through the
bindings each time; a C function pointer does not. The cfunc below reads, from one
process-wide table of addresses, which MjData it serves and where that World's
arrays live (MjData's qpos, qvel, act, qfrc_passive and the World's own water,
wrench, parameter and output buffers, all of fixed address for the World's life),
and calls the same compiled kernel (auvsim.dynamics.kernel.forcing) on them. A call
for any other MjData does nothing.

The table's address is compiled into the function, so it is compiled once per
process (about half a second) and never cached on disk. World.step installs its
row of the table, then the callback; results are bit-identical to the Python
callback's (tests/dynamics/test_passive_callback.py).
"""

from __future__ import annotations

import contextlib
import threading

import mujoco
import numba
import numpy as np
from numba import carray, types
from numba.extending import intrinsic

from auvsim.dynamics.kernel import forcing

# table layout: flags and sizes, then one address per array argument of `forcing`
ENABLED, DATA, N, NS, NP, CAPTURE = range(6)
QPOS, QVEL, ACT, WATER, WRENCH, PARAMS, STRIPS, DLIN, DQUAD, MRB, MA, MINV, MUNK, QFRC = range(6, 20)
OUT = 20  # five output arrays from here: ν̇, C_nb, v_b, w_b, v_c_b (the captured stage)
SCRATCH = 25  # five more: where the uncaptured stages write
SIZE = 30

#: the process's table (int64); the compiled callback reads it through its fixed address
TABLE = np.zeros(SIZE, np.int64)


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

    @numba.cfunc(types.void(types.voidptr, types.voidptr))
    def passive(m, d):
        tab = carray(_i64(table_address), SIZE)
        if tab[ENABLED] == 0 or _address(d) != tab[DATA]:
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


def table_row(data, n, arrays, outputs, scratch, enabled=True) -> np.ndarray:
    """A World's row of the table: `arrays` are forcing's inputs in order (qpos, qvel, act, water,
    wrench, then the seven kernel_params arrays, then qfrc), `outputs` and `scratch` five arrays
    each. Every array must be C-contiguous float64 and outlive the row (the caller keeps them)."""
    row = np.zeros(SIZE, np.int64)
    for a in (*arrays, *outputs, *scratch):
        if a.dtype != np.float64 or not a.flags.c_contiguous:
            raise ValueError("the compiled callback needs C-contiguous float64 arrays")
    row[ENABLED], row[DATA], row[N] = int(enabled), data._address, n
    row[NS], row[NP] = arrays[6].shape[0], arrays[5].shape[0]
    for k, a in enumerate(arrays):
        row[QPOS + k] = a.ctypes.data
    for k, a in enumerate(outputs):
        row[OUT + k] = a.ctypes.data
    for k, a in enumerate(scratch):
        row[SCRATCH + k] = a.ctypes.data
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
