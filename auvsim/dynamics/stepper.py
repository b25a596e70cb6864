"""Compiled stepping of a World between Python events: no Python runs per simulation step.

`World.step` does, per 10 ms step and in Python: the ocean-current update, the wave
update, the fin slew limit, `mj_step` (whose passive-force callback is already
compiled, see passive_callback.py), the divergence check and, where the step is
recorded, a copy of the captured dynamics. For 20 vehicles that Python costs about as
much as MuJoCo's own step. `advance` below does the same work for a run of steps in one
compiled call: it calls MuJoCo's C `mj_step` directly (auvsim/mujoco_c.py: its address in the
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

from collections import namedtuple

import numba
import numpy as np

from auvsim import jitcache, mujoco_c
from auvsim.dynamics import passive_callback
from auvsim.dynamics.kernel import first_bad_vehicle, slew_fins
from auvsim.dynamics.passive_callback import CAPTURE
from auvsim.dynamics.truth import TruthRows
from auvsim.environment.waves import wave_step
from auvsim.frames_jit import mj_pos_to_ned
from auvsim.sensors.common import Tap

#: the C call of one step: addresses of MuJoCo's mj_step, the mjModel and the mjData
StepCall = namedtuple("StepCall", "mj_step model data")
#: MuJoCo's arrays of the vehicles (views into MjData): qpos [7N], qvel [6N], ctrl [3N], act [3N]
MuJoCoArrays = namedtuple("MuJoCoArrays", "qpos qvel ctrl act")
#: what stays the same for a World's life (World._advance_args): the step call, MuJoCo's arrays, the
#: passive callback's table (passive_callback.TABLE), the wave kernel's arguments (waves.WaveStep),
#: the fin slew per step [rad] (0: none) and the fin targets [N, 2], the step dt [s], the callback's
#: captured outputs (passive_callback.Captured)
StepWorld = namedtuple("StepWorld", "call mj table waves fin_step fin_target dt out")
#: the divergence check's bounds: max speed² [m²/s²] and max rate² [rad²/s²]
Limits = namedtuple("Limits", "max_speed2 max_rate2")
_NO_NORMALS = np.zeros((0, 0, 2))  # a constant current's normals: none
#: the ocean current over one call (OceanCurrent.step: v = φ v + (1 − φ) v̄ + kick z): v_ned [N, 3]
#: m/s (updated in place), whether it varies, φ [N, 1], base = (1 − φ) v̄ [N, 2], kick [N, 1], the
#: normals z [N, block, 2] and the first of their columns to use
CurrentStep = namedtuple("CurrentStep", "v_ned varying phi base kick normals row0")


# error_model numpy: no check of each divisor for zero (a zero gives inf or NaN, which the
# divergence check reports), the same bits otherwise; about 3 % off a step (docs/benchmarks.md)
@numba.njit(cache=True, nogil=True, error_model="numpy")
def advance(world, limits, current, n_steps, t, j0, truth_rows, truth, tap_rows, taps):
    """Advance the world by up to n_steps steps from time t [s] (MuJoCo's d.time), steps j0.. of a
    plan. world: StepWorld; limits: Limits; current: CurrentStep. Plan step j is captured when
    truth_rows[j] or a tap_rows[., j] is >= 0 and written to that row of truth (truth.TruthRows) and of each tap
    (sensors.common.Tap; a field of length 0 is not kept). Returns (steps done, time after them,
    index of a diverged vehicle or -1); it stops after the step where a vehicle diverged."""
    call, mj, ws, out = world.call, world.mj, world.waves, world.out
    qpos, qvel, ctrl, act = mj.qpos, mj.qvel, mj.ctrl, mj.act
    v_ned = current.v_ned
    n = v_ned.shape[0]
    half = 0.5 * world.dt
    act0 = np.empty(3 * n)
    for j in range(j0, j0 + n_steps):
        rt = truth_rows[j]
        capture = rt >= 0
        for m in range(len(taps)):
            if tap_rows[m, j] >= 0:
                capture = True
                _tap_pose(taps[m], tap_rows[m, j], t, qpos)
        if rt >= 0:  # the state before the step, as World.pose and World.controls give it
            truth.time_s[rt] = t
            for i in range(n):
                mj_pos_to_ned(qpos, i, truth.pos_ned_m[rt, i])
                truth.q_nb[rt, i, 0] = qpos[7 * i + 3] * 1.0
                truth.q_nb[rt, i, 1] = qpos[7 * i + 4] * 1.0
                truth.q_nb[rt, i, 2] = qpos[7 * i + 5] * -1.0
                truth.q_nb[rt, i, 3] = qpos[7 * i + 6] * -1.0
                for a in range(3):
                    truth.commands[rt, i, a] = ctrl[3 * i + a]
                if world.fin_step > 0:
                    truth.commands[rt, i, 0] = world.fin_target[i, 0]
                    truth.commands[rt, i, 1] = world.fin_target[i, 1]
        if current.varying:  # OceanCurrent.step
            z = current.normals[:, current.row0 + j - j0]
            for i in range(n):
                for a in range(2):
                    h = v_ned[i, a] * current.phi[i, 0]
                    h += current.base[i, a]
                    h += current.kick[i, 0] * z[i, a]
                    v_ned[i, a] = h
        if ws.active:
            wave_step(qpos, qvel, t + half, half, ws, v_ned)
        if world.fin_step > 0:
            slew_fins(ctrl, world.fin_target, world.fin_step)
        if capture:
            act0[:] = act
            world.table[CAPTURE] = 1
        mujoco_c.call_mj_step(call.mj_step, call.model, call.data)
        if rt >= 0:
            for i in range(n):
                for a in range(3):
                    truth.v_b_mps[rt, i, a] = out.v_b[i, a]
                    truth.w_b_radps[rt, i, a] = out.w_b[i, a]
                    truth.v_c_b[rt, i, a] = out.v_c_b[i, a]
                    truth.actuators[rt, i, a] = act0[3 * i + a]
                for a in range(6):
                    truth.nu_dot[rt, i, a] = out.nu_dot[i, a]
        for m in range(len(taps)):
            rp = tap_rows[m, j]
            if rp >= 0:
                _tap_evaluation(taps[m], rp, out)
        t = t + world.dt  # what MuJoCo's integrators do to d.time (World.advance checks it)
        bad = first_bad_vehicle(qpos, qvel, limits.max_speed2, limits.max_rate2)
        if bad >= 0:
            return j - j0 + 1, t, bad
    return n_steps, t, -1


@numba.njit(cache=True)
def _tap_pose(tap, row, t, qpos):
    """Time and position (before the step) into a tap's row; a position field of length 0 is skipped."""
    tap.time[row] = t
    if tap.pos_ned.shape[0]:
        for i in range(tap.pos_ned.shape[1]):
            mj_pos_to_ned(qpos, i, tap.pos_ned[row, i])


@numba.njit(cache=True)
def _tap_evaluation(tap, row, out):
    """The captured evaluation (passive_callback.Captured) into a tap's row (fields of length 0 are skipped)."""
    for i in range(out.nu_dot.shape[0]):
        if tap.C_nb.shape[0]:
            for a in range(3):
                for b in range(3):
                    tap.C_nb[row, i, a, b] = out.C_nb[i, a, b]
        for a in range(3):
            if tap.v_b.shape[0]:
                tap.v_b[row, i, a] = out.v_b[i, a]
            if tap.w_b.shape[0]:
                tap.w_b[row, i, a] = out.w_b[i, a]
            if tap.down.shape[0]:
                tap.down[row, i, a] = out.C_nb[i, 2, a]
        if tap.nu_dot.shape[0]:
            for a in range(6):
                tap.nu_dot[row, i, a] = out.nu_dot[i, a]


class Advancer:
    """World.advance over a plan of steps (World.advancer): the compiled stepper's arguments and the
    plan's rows, checked against the buffers once (compiled code does not check bounds)."""

    def __init__(self, world, truth_rows, truth: tuple, tap_rows, taps: tuple):
        truth_rows = np.asarray(truth_rows, np.int64)
        tap_rows = np.asarray(tap_rows, np.int64).reshape(len(taps), -1)
        if truth_rows.ndim != 1 or tap_rows.shape[1] != len(truth_rows):
            raise ValueError(f"World.advance: need {len(truth_rows)} truth rows and {len(truth_rows)} rows per tap")
        for rows, buffers in ((truth_rows, truth), *zip(tap_rows, taps)):
            top = int(rows.max()) if rows.size else -1
            kept = [b for b in buffers if len(b)]  # a tap's fields of length 0 are not written
            if top >= 0 and any(len(b) <= top or (b.ndim > 1 and b.shape[1] != world.n) for b in kept):
                raise ValueError(f"World.advance: row {top} or {world.n} vehicles do not fit the buffers")
        self.world = world
        self.truth_rows, self.tap_rows = truth_rows, tap_rows
        self.truth, self.taps = TruthRows(*truth), tuple(Tap(*tap) for tap in taps)  # named for the stepper
        self.static = world._advance_args()
        self.limits = Limits(world.max_speed_mps**2, world.max_rate_rps**2)
        self.advance = None  # the compiled entry point, once the first call has typed the arguments

    def __call__(self, j0: int, j1: int) -> None:
        """Steps j0..j1-1 of the plan. Raises SimulationDiverged like World.step."""
        if not 0 <= j0 <= j1 <= len(self.truth_rows):
            raise ValueError(f"World.advance: steps {j0}..{j1} are outside the plan's {len(self.truth_rows)}")
        w = self.world
        d, cur = w.data, w.current
        phi, base, kick = cur.coefficients(w.dt)
        j = j0
        while j < j1:
            if cur.varying:
                normals, row0, k = cur.normals.rows(j1 - j)
            else:
                normals, row0, k = _NO_NORMALS, 0, j1 - j
            current = CurrentStep(cur.v_ned, cur.varying, phi, base, kick, normals, row0)
            args = (
                self.static,
                self.limits,
                current,
                k,
                d.time,
                j,
                self.truth_rows,
                self.truth,
                self.tap_rows,
                self.taps,
            )
            if self.advance is None:
                done, t, diverged = advance(*args)
                self.advance = compiled_entry(advance, args)
            else:
                done, t, diverged = self.advance(*args)
            if cur.varying:
                cur.normals.take(done)
            if t != d.time:
                raise RuntimeError(f"compiled stepping lost MuJoCo's time: {t!r} against {d.time!r}")
            if diverged >= 0:
                w._check()
            j += k


def compiled_entry(dispatcher, args: tuple):
    """The compiled function a numba dispatcher chose for `args`, to call directly with arguments of the
    same types: the dispatcher types every argument on every call, about 25 us for advance's nested
    named tuples (one call per controller step: 2 % of a 20-vehicle batch's stepping), the entry point
    none. An Advancer's arguments keep their types (the same arrays; the plan's rows whole, with an
    offset, not slices whose layout could change). The dispatcher itself where it matched the
    arguments through a conversion (no overload of exactly their types)."""
    try:
        return dispatcher.overloads[tuple(dispatcher.typeof_pyval(a) for a in args)].entry_point
    except (AttributeError, KeyError):  # another numba's internals, or a converting match
        return dispatcher


# numba's cache keys advance on this file only; it inlines these functions, passive_callback's CAPTURE and
# mujoco_c's call of mj_step
jitcache.depends_on(_tap_pose, mj_pos_to_ned)
jitcache.depends_on(
    advance,
    _tap_pose,
    _tap_evaluation,
    first_bad_vehicle,
    slew_fins,
    wave_step,
    mj_pos_to_ned,
    passive_callback,
    mujoco_c,
)
