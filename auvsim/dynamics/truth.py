"""Ground truth recorded from the dynamics at the simulation rate.

Every array is [K samples, N vehicles, ...]; names carry frame and unit.
Both accelerations come from the equations of motion at the sampled state
(the first integrator stage of the following step), never from differencing.
"""

from __future__ import annotations

import dataclasses
from collections import namedtuple

import numpy as np

from auvsim import frames

#: field name -> (trailing shape, unit, frame, description)
FIELDS = {
    "pos_ned_m": ((3,), "m", "NED", "position of the body origin CO"),
    "q_nb": ((4,), "1", "body FRD -> NED", "attitude quaternion (w, x, y, z)"),
    "euler_rad": ((3,), "rad", "ZYX", "roll, pitch, yaw"),
    "v_b_mps": ((3,), "m/s", "body FRD", "velocity over ground"),
    "v_water_b_mps": ((3,), "m/s", "body FRD", "velocity relative to the water"),
    "w_b_radps": ((3,), "rad/s", "body FRD", "angular rate"),
    "vdot_b_mps2": ((3,), "m/s^2", "body FRD", "d/dt of the body-frame ground velocity"),
    "a_inertial_b_mps2": ((3,), "m/s^2", "body FRD", "inertial acceleration C_nb^T dv_NED/dt = vdot_b + w x v_b"),
    "specific_force_b_mps2": ((3,), "m/s^2", "body FRD", "specific force a - g at CO (level, at rest: [0, 0, -g])"),
    "wdot_b_radps2": ((3,), "rad/s^2", "body FRD", "angular acceleration"),
    "current_ned_mps": ((3,), "m/s", "NED", "water velocity: ocean current plus wave orbital velocity"),
    "actuators": ((3,), "rad, rad, rpm", "-", "actuator states: rudder, stern planes, propeller"),
    "commands": ((3,), "rad, rad, rpm", "-", "actuator commands before saturation"),
    "altitude_m": ((), "m", "-", "vertical distance from CO down to the seabed (NaN: no seabed below)"),
}


@dataclasses.dataclass
class GroundTruth:
    """Recorded truth: time_s [K] plus one [K, N, ...] array per entry of FIELDS."""

    time_s: np.ndarray
    arrays: dict

    def __getattr__(self, name):
        try:
            return self.__dict__["arrays"][name]
        except KeyError:
            raise AttributeError(name) from None

    def vehicle(self, i: int) -> dict:
        """All fields of vehicle i as [K, ...] arrays (plus time_s)."""
        out = {k: v[:, i] for k, v in self.arrays.items()}
        out["time_s"] = self.time_s
        return out


#: the raw ground truth kept per sample: name -> width (NED position m, q_nb, v_b m/s, w_b rad/s and
#: current v_c_b m/s in body FRD, ν̇, actuators, commands); the rest is derived in result()
RAW = {
    "pos_ned_m": 3,
    "q_nb": 4,
    "v_b_mps": 3,
    "w_b_radps": 3,
    "v_c_b": 3,
    "nu_dot": 6,
    "actuators": 3,
    "commands": 3,
}
#: the buffers that the compiled stepper (stepper.advance) writes a sample into: time_s [K], then
#: RAW's arrays [K, N, width] by the same names
TruthRows = namedtuple("TruthRows", ["time_s", *RAW])


class TruthRecorder:
    """Preallocated buffers filled one sample at a time from a World.

    Per sample it copies only the raw state and ν̇; the derived fields (Euler
    angles, both accelerations, specific force, current in NED, altitude) are
    computed for all samples at once in `result()`."""

    RAW = RAW

    def __init__(self, n_samples: int, n_vehicles: int, gravity: float, seabed=None):
        self.k = 0
        self.g = gravity
        self.seabed = seabed
        self.time_s = np.empty(n_samples)
        self.raw = {name: np.empty((n_samples, n_vehicles, d)) for name, d in self.RAW.items()}

    def record(self, pos_ned, q_nb, ev, commands):
        """Store one sample: position/attitude and the Evaluation `ev` at the same instant."""
        k, r = self.k, self.raw
        self.time_s[k] = ev.time_s
        r["pos_ned_m"][k] = pos_ned
        r["q_nb"][k] = q_nb
        r["v_b_mps"][k] = ev.v_b
        r["w_b_radps"][k] = ev.w_b
        r["v_c_b"][k] = ev.v_c_b
        r["nu_dot"][k] = ev.nu_dot
        r["actuators"][k] = ev.act
        r["commands"][k] = commands
        self.k += 1

    def rows(self) -> TruthRows:
        """The buffers World.advance writes samples into (TruthRows: time_s [K], then RAW's arrays)."""
        return TruthRows(self.time_s, **self.raw)

    def filled(self, k: int) -> None:
        """Samples 0..k-1 are now in the buffers (written by World.advance)."""
        self.k = k

    #: samples per block in result(): the derived fields are computed block by block into
    #: preallocated arrays, so a large batch needs no full-size temporaries
    BLOCK = 4096

    def result(self) -> GroundTruth:
        """The recorded samples with their derived fields (compiled, frames_jit.truth_derived;
        result_numpy is the reference). It hands the buffers over: one call."""
        return self._result(compiled=True)

    def result_numpy(self) -> GroundTruth:
        """`result` with the derived fields in numpy (frames.py), for tests."""
        return self._result(compiled=False)

    def _result(self, compiled: bool) -> GroundTruth:
        if self.raw is None:
            raise RuntimeError("TruthRecorder.result: its buffers were handed over by an earlier call (one call)")
        k = self.k
        full = k == len(self.time_s)
        r = {n: v[:k] for n, v in self.raw.items()}
        own = (lambda x: x) if full else (lambda x: x.copy())  # a full buffer (or view) is handed over, not copied
        shape = r["pos_ned_m"].shape
        a = {
            "pos_ned_m": own(r["pos_ned_m"]),
            "q_nb": own(r["q_nb"]),
            "euler_rad": np.empty(shape),
            "v_b_mps": own(r["v_b_mps"]),
            "v_water_b_mps": np.empty(shape),
            "w_b_radps": own(r["w_b_radps"]),
            "vdot_b_mps2": np.empty(shape),
            "a_inertial_b_mps2": np.empty(shape),
            "specific_force_b_mps2": np.empty(shape),
            "wdot_b_radps2": np.empty(shape),
            "current_ned_mps": np.empty(shape),
            "actuators": own(r["actuators"]),
            "commands": own(r["commands"]),
            "altitude_m": np.empty(shape[:2]),
        }
        from auvsim.frames_jit import truth_derived  # numba: not imported by readers of FIELDS

        names = ("v_water_b_mps", "vdot_b_mps2", "a_inertial_b_mps2", "specific_force_b_mps2", "wdot_b_radps2")
        C = np.empty((min(k, self.BLOCK),) + shape[1:2] + (3, 3))
        for s in range(0, k, self.BLOCK):
            b = slice(s, min(k, s + self.BLOCK))
            q, v_b, w_b, nu_dot, v_c_b = (r[n][b] for n in ("q_nb", "v_b_mps", "w_b_radps", "nu_dot", "v_c_b"))
            if compiled:
                Cb = C[: b.stop - b.start]
                truth_derived(
                    q, v_b, w_b, nu_dot, v_c_b, self.g, Cb, *(a[n][b] for n in names), a["current_ned_mps"][b]
                )
            else:
                Cb = frames.quat_to_rotmat(q)
                acc = nu_dot[..., :3] + frames.cross(w_b, v_b)
                a["v_water_b_mps"][b] = v_b - v_c_b
                a["vdot_b_mps2"][b] = nu_dot[..., :3]
                a["a_inertial_b_mps2"][b] = acc
                a["specific_force_b_mps2"][b] = acc - self.g * Cb[..., 2, :]
                a["wdot_b_radps2"][b] = nu_dot[..., 3:]
                a["current_ned_mps"][b] = frames.apply(Cb, v_c_b)
            a["euler_rad"][b] = frames.rotmat_to_euler(Cb)
            a["altitude_m"][b] = self.seabed.altitude(r["pos_ned_m"][b]) if self.seabed is not None else np.nan
        self.raw = None  # the buffers now belong to the result (or are garbage)
        return GroundTruth(self.time_s[:k].copy(), a)
