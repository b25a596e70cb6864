"""Ground truth recorded from the dynamics at the simulation rate.

Every array is [K samples, N vehicles, ...]; names carry frame and unit.
Both accelerations come from the equations of motion at the sampled state
(the first integrator stage of the following step), never from differencing.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from . import frames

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
    "current_ned_mps": ((3,), "m/s", "NED", "ocean current"),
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


class TruthRecorder:
    """Preallocated buffers filled one sample at a time from a World."""

    def __init__(self, n_samples: int, n_vehicles: int, gravity: float, seabed=None):
        self.k = 0
        self.g = gravity
        self.seabed = seabed
        self.time_s = np.empty(n_samples)
        self.arrays = {name: np.empty((n_samples, n_vehicles) + shape) for name, (shape, *_r) in FIELDS.items()}

    def record(self, pos_ned, q_nb, ev, commands):
        """Store one sample: position/attitude and the Evaluation `ev` at the same instant."""
        k = self.k
        a = self.arrays
        self.time_s[k] = ev.time_s
        a["pos_ned_m"][k] = pos_ned
        a["q_nb"][k] = q_nb
        a["euler_rad"][k] = frames.rotmat_to_euler(ev.C_nb)
        a["v_b_mps"][k] = ev.v_b
        a["v_water_b_mps"][k] = ev.v_b - ev.v_c_b
        a["w_b_radps"][k] = ev.w_b
        vdot = ev.nu_dot[:, :3]
        a["vdot_b_mps2"][k] = vdot
        acc = vdot + frames.cross(ev.w_b, ev.v_b)
        a["a_inertial_b_mps2"][k] = acc
        a["specific_force_b_mps2"][k] = acc - self.g * ev.C_nb[:, 2, :]
        a["wdot_b_radps2"][k] = ev.nu_dot[:, 3:]
        a["current_ned_mps"][k] = frames.apply(ev.C_nb, ev.v_c_b)
        a["actuators"][k] = ev.act
        a["commands"][k] = commands
        a["altitude_m"][k] = self.seabed.altitude(pos_ned) if self.seabed is not None else np.nan
        self.k += 1

    def result(self) -> GroundTruth:
        k = self.k
        return GroundTruth(self.time_s[:k].copy(), {n: v[:k].copy() for n, v in self.arrays.items()})
