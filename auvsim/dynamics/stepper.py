"""Compiled stepping of a World between Python events: no Python runs per simulation step.

`World.step` does, per 10 ms step and in Python: the ocean-current update, the wave
update, the fin slew limit, `mj_step` (whose passive-force callback is already
compiled, see passive_callback.py), the divergence check and, where the step is
recorded, a copy of the captured dynamics. For 20 vehicles that Python costs about as
much as MuJoCo's own step. `advance` below does the same work for a run of steps in one
compiled call: it calls MuJoCo's C `mj_step` directly (its address from libmujoco, the
library the Python bindings load) and writes the recorded rows straight into the
ground-truth recorder's arrays and the evaluation taps (the IMU's, the depth sensor's and
the DVL's buffers). `simulate.run`
calls it between the steps where Python must run (the controller, the DVL and depth
sensors); the result is bit-identical to stepping with `World.step`
(tests/dynamics/test_stepper.py).

Frames: MuJoCo's raw arrays (world NWU, body FLU) in; recorded rows in NED/FRD as
`World.pose`, `World.controls` and `Evaluation` give them.
"""

from __future__ import annotations

import ctypes
import glob
import os

import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from auvsim import jitcache
from auvsim.dynamics import passive_callback
from auvsim.dynamics.kernel import first_bad_vehicle, slew_fins
from auvsim.dynamics.passive_callback import CAPTURE
from auvsim.environment.waves import wave_step_kernel
from auvsim.frames_jit import mj_pos_to_ned


def _libmujoco() -> ctypes.CDLL:
    """The shared library the mujoco bindings loaded (the same instance: same path)."""
    here = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(here, "libmujoco.so*")) + glob.glob(os.path.join(here, "libmujoco*.dylib")))
    if not found:
        raise ImportError(f"libmujoco not found beside the mujoco bindings in {here}")
    return ctypes.CDLL(found[0])


_MJ_STEP = None


def mj_step_address() -> int:
    """Address of MuJoCo's C function mj_step(const mjModel*, mjData*)."""
    global _MJ_STEP
    if _MJ_STEP is None:
        _MJ_STEP = ctypes.cast(_libmujoco().mj_step, ctypes.c_void_p).value
    return _MJ_STEP


@intrinsic
def _call_mj_step(typingctx, function, model, data):
    """Call the C function at address `function` with two pointers given as int64 addresses."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        vp = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [vp, vp])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(fn, [builder.inttoptr(args[1], vp), builder.inttoptr(args[2], vp)])
        return context.get_dummy_value()

    return sig, codegen


# error_model numpy: no check of each divisor for zero (a zero gives inf or NaN, which the
# divergence check reports), the same bits otherwise; about 3 % off a step (docs/benchmarks.md)
@numba.njit(cache=True, nogil=True, error_model="numpy")
def advance(
    calls,
    n_steps,
    t,
    dt,
    mj,
    table,
    current,
    waves,
    fins,
    limits,
    out,
    truth_rows,
    truth,
    tap_rows,
    taps,
):
    """Advance the world by up to n_steps steps of dt [s] from time t [s] (MuJoCo's d.time).

    calls: (mj_step address, mjModel address, mjData address); mj: MuJoCo's (qpos, qvel, ctrl,
    act) of the vehicles; table: passive_callback.TABLE; current: (v_ned [N,3], varying, φ [N,1],
    base [N,2], kick [N,1], normals [N,block,2], first row); waves: (active, the arguments of
    waves.wave_step_kernel after t_mid and half_dt); fins: (slew per step [rad], targets [N,2]);
    limits: (max speed², max rate²); out: the callback's captured outputs (ν̇, C_nb, v_b, w_b,
    v_c_b). Step j (0-based) is captured when truth_rows[j] or a tap_rows[., j] is >= 0 and
    written to that row of truth (time [K], pos_ned, q_nb, v_b, w_b, v_c_b, ν̇, actuators,
    commands) and of each tap (time [K], pos_ned, ν̇, v_b, w_b, C_nb's third row, C_nb; a field
    of length 0 is not kept). Returns (steps done, time after them, index of a diverged vehicle or
    -1); it stops after the step where a vehicle diverged."""
    f_step, m_addr, d_addr = calls
    qpos, qvel, ctrl, act = mj
    v_ned, varying, phi, base, kick, normals, row0 = current
    active, amp, omega, wk, dir_ne, phase, M_a, m_disp, r_b, ext, water, wrench = waves
    fin_step, fin_target = fins
    max_speed2, max_rate2 = limits
    o_nd, o_C, o_vb, o_wb, o_vcb = out
    t_time, t_pos, t_q, t_vb, t_wb, t_vcb, t_nd, t_act, t_cmd = truth
    n = v_ned.shape[0]
    half = 0.5 * dt
    act0 = np.empty(3 * n)
    for j in range(n_steps):
        rt = truth_rows[j]
        capture = rt >= 0
        for m in range(len(taps)):
            if tap_rows[m, j] >= 0:
                capture = True
                _tap_pose(taps[m], tap_rows[m, j], t, qpos)
        if rt >= 0:  # the state before the step, as World.pose and World.controls give it
            t_time[rt] = t
            for i in range(n):
                mj_pos_to_ned(qpos, i, t_pos[rt, i])
                t_q[rt, i, 0] = qpos[7 * i + 3] * 1.0
                t_q[rt, i, 1] = qpos[7 * i + 4] * 1.0
                t_q[rt, i, 2] = qpos[7 * i + 5] * -1.0
                t_q[rt, i, 3] = qpos[7 * i + 6] * -1.0
                for a in range(3):
                    t_cmd[rt, i, a] = ctrl[3 * i + a]
                if fin_step > 0:
                    t_cmd[rt, i, 0] = fin_target[i, 0]
                    t_cmd[rt, i, 1] = fin_target[i, 1]
        # OceanCurrent.step: v = φ v + (1 − φ) v̄ + kick z
        if varying:
            z = normals[:, row0 + j]
            for i in range(n):
                for a in range(2):
                    h = v_ned[i, a] * phi[i, 0]
                    h += base[i, a]
                    h += kick[i, 0] * z[i, a]
                    v_ned[i, a] = h
        if active:
            wave_step_kernel(
                qpos, qvel, t + half, half, amp, omega, wk, dir_ne, phase, M_a, m_disp, r_b, v_ned, ext, water, wrench
            )
        if fin_step > 0:
            slew_fins(ctrl, fin_target, fin_step)
        if capture:
            act0[:] = act
            table[CAPTURE] = 1
        _call_mj_step(f_step, m_addr, d_addr)
        if rt >= 0:
            for i in range(n):
                for a in range(3):
                    t_vb[rt, i, a] = o_vb[i, a]
                    t_wb[rt, i, a] = o_wb[i, a]
                    t_vcb[rt, i, a] = o_vcb[i, a]
                    t_act[rt, i, a] = act0[3 * i + a]
                for a in range(6):
                    t_nd[rt, i, a] = o_nd[i, a]
        for m in range(len(taps)):
            rp = tap_rows[m, j]
            if rp >= 0:
                _tap_evaluation(taps[m], rp, o_nd, o_vb, o_wb, o_C)
        t = t + dt  # what MuJoCo's integrators do to d.time (World.advance checks it)
        bad = first_bad_vehicle(qpos, qvel, max_speed2, max_rate2)
        if bad >= 0:
            return j + 1, t, bad
    return n_steps, t, -1


@numba.njit(cache=True)
def _tap_pose(tap, row, t, qpos):
    """Time and position (before the step) into a tap's row; a position field of length 0 is skipped."""
    p_time, p_pos = tap[0], tap[1]
    p_time[row] = t
    if p_pos.shape[0]:
        for i in range(p_pos.shape[1]):
            mj_pos_to_ned(qpos, i, p_pos[row, i])


@numba.njit(cache=True)
def _tap_evaluation(tap, row, o_nd, o_vb, o_wb, o_C):
    """The captured evaluation into a tap's row (fields of length 0 are skipped)."""
    p_nd, p_v, p_w, p_down, p_C = tap[2], tap[3], tap[4], tap[5], tap[6]
    for i in range(o_nd.shape[0]):
        if p_C.shape[0]:
            for a in range(3):
                for b in range(3):
                    p_C[row, i, a, b] = o_C[i, a, b]
        for a in range(3):
            if p_v.shape[0]:
                p_v[row, i, a] = o_vb[i, a]
            if p_w.shape[0]:
                p_w[row, i, a] = o_wb[i, a]
            if p_down.shape[0]:
                p_down[row, i, a] = o_C[i, 2, a]
        if p_nd.shape[0]:
            for a in range(6):
                p_nd[row, i, a] = o_nd[i, a]


# numba's cache keys advance on this file only; it inlines these functions and passive_callback's CAPTURE
jitcache.depends_on(_tap_pose, mj_pos_to_ned)
jitcache.depends_on(
    advance, _tap_pose, _tap_evaluation, first_bad_vehicle, slew_fins, wave_step_kernel, mj_pos_to_ned, passive_callback
)
