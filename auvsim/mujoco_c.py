"""MuJoCo's C functions called from compiled (numba) code, with no trip through the Python bindings.

`address(name)` is a function's address in the shared library the mujoco bindings loaded (the same
instance, so the same mjModel and mjData layout); the intrinsics below call such an address with the
model, data and array pointers given as int64 addresses (`model._address`, `data._address`,
`array.ctypes.data`). Used by the compiled stepping (dynamics/stepper.py: mj_step) and the DVL's
beams (sensors/dvl.py: mj_rayHfield).
"""

from __future__ import annotations

import ctypes
import glob
import os

import mujoco
from llvmlite import ir
from numba import types
from numba.extending import intrinsic


def _libmujoco() -> ctypes.CDLL:
    """The shared library the mujoco bindings loaded (the same instance: same path)."""
    here = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(here, "libmujoco.so*")) + glob.glob(os.path.join(here, "libmujoco*.dylib")))
    if not found:
        raise ImportError(f"libmujoco not found beside the mujoco bindings in {here}")
    return ctypes.CDLL(found[0])


_ADDRESSES: dict = {}


def address(name: str) -> int:
    """Address of MuJoCo's C function `name` (e.g. "mj_step")."""
    if name not in _ADDRESSES:
        _ADDRESSES[name] = ctypes.cast(getattr(_libmujoco(), name), ctypes.c_void_p).value
    return _ADDRESSES[name]


@intrinsic
def call_mj_step(typingctx, function, model, data):
    """mj_step(const mjModel*, mjData*) at address `function`, the two pointers as int64 addresses."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        vp = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [vp, vp])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(fn, [builder.inttoptr(args[1], vp), builder.inttoptr(args[2], vp)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_mj_ray_hfield(typingctx, function, model, data, geomid, pnt, vec, normal):
    """mj_rayHfield(const mjModel*, const mjData*, int geomid, const mjtNum pnt[3], const mjtNum vec[3],
    mjtNum normal[3]) at address `function`: the distance along vec to the heightfield geom `geomid`
    (-1 where the ray misses it), its surface normal written to `normal`; every pointer an int64
    address, geomid an int64 (passed as C int)."""
    sig = types.float64(types.int64, types.int64, types.int64, types.int64, types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        vp, dp, i32 = ir.IntType(8).as_pointer(), ir.DoubleType().as_pointer(), ir.IntType(32)
        fnty = ir.FunctionType(ir.DoubleType(), [vp, vp, i32, dp, dp, dp])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        call_args = [
            builder.inttoptr(args[1], vp),
            builder.inttoptr(args[2], vp),
            builder.trunc(args[3], i32),
            *(builder.inttoptr(a, dp) for a in args[4:]),
        ]
        return builder.call(fn, call_args)

    return sig, codegen
