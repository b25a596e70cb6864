"""Speed, heading and depth autopilots, vectorised over N vehicles.

- Speed: rpm = feed-forward(u_d) + PI on the surge error (ground surge u, FRD, m/s).
- Heading: rudder = PID on the wrapped heading error with rate feedback on r.
- Depth: cascade — depth error -> pitch command (saturated at ±pitch_max),
  pitch error -> stern planes with pitch-rate feedback q.
Every output is saturated at the actuator limits; integrators use conditional
integration (frozen while the output is saturated in the same direction), so a
long saturation does not wind up. Sign conventions (Fossen): positive rudder
turns to starboard (ψ̇ > 0), positive stern planes pitch the nose down.
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np

from auvsim.dynamics.steady import surge_speed
from auvsim.frames import wrap_angle
from auvsim.vehicles.loader import Vehicle


@dataclasses.dataclass(frozen=True)
class AutopilotGains:
    """Gains in SI units (rad, s, m, rpm)."""

    speed_kp: float  # rpm per m/s
    speed_ki: float  # rpm per m
    heading_kp: float  # rad rudder per rad error
    heading_ki: float  # rad rudder per rad s
    heading_kd: float  # rad rudder per rad/s of yaw rate
    depth_kp: float  # rad pitch per m
    depth_ki: float  # rad pitch per m s
    pitch_max_deg: float  # pitch command limit
    pitch_kp: float  # rad planes per rad pitch error
    pitch_kd: float  # rad planes per rad/s of pitch rate


#: tuned by step responses (tests/guidance/test_autopilot.py checks them)
DEFAULT_GAINS = {
    "remus100_fossen": AutopilotGains(
        speed_kp=400.0,
        speed_ki=40.0,
        heading_kp=1.2,
        heading_ki=0.02,
        heading_kd=1.2,
        depth_kp=0.08,
        depth_ki=0.001,
        pitch_max_deg=25.0,
        pitch_kp=1.5,
        pitch_kd=1.0,
    ),
    "snapir_a18d": AutopilotGains(
        speed_kp=200.0,
        speed_ki=10.0,
        heading_kp=1.5,
        heading_ki=0.01,
        heading_kd=4.0,
        depth_kp=0.05,
        depth_ki=0.0005,
        pitch_max_deg=20.0,
        pitch_kp=1.5,
        pitch_kd=2.0,
    ),
}


def gains_for(vehicle: Vehicle) -> AutopilotGains:
    """The vehicle file's autopilot_* gains, else the tuned defaults of a shipped vehicle of that name;
    ValueError naming the vehicle file when it has neither."""
    if vehicle.autopilot:
        return AutopilotGains(**vehicle.autopilot)
    if vehicle.name in DEFAULT_GAINS:
        return DEFAULT_GAINS[vehicle.name]
    raise ValueError(
        f"{vehicle.path}: no autopilot gains: add the autopilot_* fields "
        f"({', '.join(f.name for f in dataclasses.fields(AutopilotGains))}) to its <custom> section"
    )


#: feed-forward tables already solved in this process, by vehicle (name and hydrodynamic fields)
_FF_TABLES: dict = {}


def _feedforward_table(vehicle: Vehicle):
    """(level speeds [m/s], rpms): the steady straight-run speed at 33 rpms from 0 to the limit
    (one brentq each), solved once per vehicle definition in a process."""
    key = (
        vehicle.name,
        np.asarray(vehicle.M_rb).tobytes(),
        np.asarray(vehicle.M_a).tobytes(),
        repr(sorted((k, np.asarray(v).tolist()) for k, v in vehicle.hydro.items())),
    )
    if key not in _FF_TABLES:
        rpms = np.linspace(0.0, vehicle.max_rpm, 33)
        speeds = np.array([0.0] + [surge_speed(vehicle, r) for r in rpms[1:]])
        _FF_TABLES[key] = (speeds, rpms)
    speeds, rpms = _FF_TABLES[key]
    return speeds.copy(), rpms.copy()


class Autopilot:
    """Closed-loop commands for N vehicles of one type; call `update` at a fixed period dt_s."""

    def __init__(self, vehicle: Vehicle, n: int, dt_s: float, gains: AutopilotGains | None = None):
        self.vehicle = vehicle
        self.n = n
        self.dt = dt_s
        if gains is None:
            gains = gains_for(vehicle)
        self.g = gains
        self.fin_max = vehicle.fin_max_rad
        self.rpm_max = vehicle.max_rpm
        self._ff_speed, self._ff_rpm = _feedforward_table(vehicle)
        self.i_speed = np.zeros(n)
        self.i_heading = np.zeros(n)
        self.i_depth = np.zeros(n)
        g = gains  # as the compiled update takes them, and its limits
        self._gains = (g.speed_kp, g.speed_ki, g.heading_kp, g.heading_ki, g.heading_kd, g.depth_kp, g.depth_ki)
        self._gains += (g.pitch_kp, g.pitch_kd, float(np.deg2rad(g.pitch_max_deg)), dt_s, self.fin_max, self.rpm_max)
        self._gains = tuple(float(x) for x in self._gains)
        self._no_override = np.full(n, np.nan)

    def reset(self):
        self.i_speed[:] = 0
        self.i_heading[:] = 0
        self.i_depth[:] = 0

    def feedforward_rpm(self, speed_mps):
        """rpm that holds speed_mps [m/s] level and straight in still water."""
        return np.interp(speed_mps, self._ff_speed, self._ff_rpm)

    def update(
        self, euler_rad, v_b, w_b, depth_m, speed_d, heading_d, depth_d, rudder_override=None, stern_override=None
    ):
        """Commands (rudder [rad], stern planes [rad], rpm), each [N].

        euler_rad [N,3] ZYX; v_b, w_b [N,3] FRD; depth_m [N] (NED z); targets [N]:
        speed_d [m/s], heading_d [rad], depth_d [m]. Overrides [N] (NaN = autopilot)
        give open-loop fin angles [rad] for maneuvers like constant-rudder turns.
        """
        ff = self.feedforward_rpm(speed_d)  # numpy: np.interp and the wrap stay as in update_numpy
        e_psi = wrap_angle(heading_d - euler_rad[:, 2])
        out = np.empty((3, self.n))
        _update_kernel(
            ff,
            e_psi,
            euler_rad,
            v_b,
            w_b,
            np.asarray(depth_m, float),
            self._per_vehicle(speed_d),
            self._per_vehicle(depth_d),
            self._per_vehicle(rudder_override),
            self._per_vehicle(stern_override),
            self._gains,
            self.i_speed,
            self.i_heading,
            self.i_depth,
            out,
        )
        return out[0], out[1], out[2]

    def _per_vehicle(self, x) -> np.ndarray:
        """A target or override as float64 [N] (None: NaN, no override)."""
        if x is None:
            return self._no_override
        x = np.asarray(x, float)
        return x if x.shape == (self.n,) else np.broadcast_to(x, (self.n,))

    def update_numpy(
        self, euler_rad, v_b, w_b, depth_m, speed_d, heading_d, depth_d, rudder_override=None, stern_override=None
    ):
        """`update` in numpy (the reference the compiled kernel is tested against, bit for bit)."""
        g, dt = self.g, self.dt
        pitch, yaw = euler_rad[:, 1], euler_rad[:, 2]
        q, r = w_b[:, 1], w_b[:, 2]
        # speed
        e_u = speed_d - v_b[:, 0]
        raw = self.feedforward_rpm(speed_d) + g.speed_kp * e_u + g.speed_ki * self.i_speed
        rpm = np.clip(raw, 0.0, self.rpm_max)
        free = (raw == rpm) | (np.sign(e_u) != np.sign(raw - rpm))
        self.i_speed += np.where(free, e_u * dt, 0.0)
        # heading
        e_psi = wrap_angle(heading_d - yaw)
        raw = g.heading_kp * e_psi + g.heading_ki * self.i_heading - g.heading_kd * r
        rudder = np.clip(raw, -self.fin_max, self.fin_max)
        free = (raw == rudder) | (np.sign(e_psi) != np.sign(raw - rudder))
        self.i_heading += np.where(free, e_psi * dt, 0.0)
        # depth -> pitch -> stern planes (positive planes: nose down)
        pmax = np.deg2rad(g.pitch_max_deg)
        e_z = depth_d - depth_m
        raw_p = -(g.depth_kp * e_z + g.depth_ki * self.i_depth)
        pitch_d = np.clip(raw_p, -pmax, pmax)
        free = (raw_p == pitch_d) | (np.sign(-e_z) != np.sign(raw_p - pitch_d))
        self.i_depth += np.where(free, e_z * dt, 0.0)
        stern = np.clip(g.pitch_kp * (pitch - pitch_d) + g.pitch_kd * q, -self.fin_max, self.fin_max)
        if rudder_override is not None:
            rudder = np.where(np.isnan(rudder_override), rudder, np.clip(rudder_override, -self.fin_max, self.fin_max))
        if stern_override is not None:
            stern = np.where(np.isnan(stern_override), stern, np.clip(stern_override, -self.fin_max, self.fin_max))
        return rudder, stern, rpm


@numba.njit(cache=True, inline="always")
def _clip(x, lo, hi):
    """np.clip for one finite float: max(x, lo) then min(., hi), ties to the bound as numpy."""
    t = x if x > lo else lo
    return t if t < hi else hi


@numba.njit(cache=True, inline="always")
def _sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else (0.0 if x == 0 else x))


@numba.njit(cache=True)
def _update_kernel(ff, e_psi, euler, v_b, w_b, depth, speed_d, depth_d, rud_ov, st_ov, gains, i_u, i_psi, i_z, out):
    """Autopilot.update for N vehicles after the feed-forward rpm `ff` and the wrapped heading error:
    the same operations in the same order as update_numpy; writes rudder, stern [rad], rpm into
    out [3, N] and advances the integrators in place."""
    kp_u, ki_u, kp_psi, ki_psi, kd_psi, kp_z, ki_z, kp_th, kd_th, pmax, dt, fin, rpm_max = gains
    for i in range(ff.shape[0]):
        e_u = speed_d[i] - v_b[i, 0]
        raw = ff[i] + kp_u * e_u + ki_u * i_u[i]
        rpm = _clip(raw, 0.0, rpm_max)
        free = raw == rpm or _sign(e_u) != _sign(raw - rpm)
        i_u[i] += e_u * dt if free else 0.0
        e = e_psi[i]
        raw = kp_psi * e + ki_psi * i_psi[i] - kd_psi * w_b[i, 2]
        rudder = _clip(raw, -fin, fin)
        free = raw == rudder or _sign(e) != _sign(raw - rudder)
        i_psi[i] += e * dt if free else 0.0
        e_z = depth_d[i] - depth[i]
        raw_p = -(kp_z * e_z + ki_z * i_z[i])
        pitch_d = _clip(raw_p, -pmax, pmax)
        free = raw_p == pitch_d or _sign(-e_z) != _sign(raw_p - pitch_d)
        i_z[i] += e_z * dt if free else 0.0
        stern = _clip(kp_th * (euler[i, 1] - pitch_d) + kd_th * w_b[i, 1], -fin, fin)
        if not np.isnan(rud_ov[i]):
            rudder = _clip(rud_ov[i], -fin, fin)
        if not np.isnan(st_ov[i]):
            stern = _clip(st_ov[i], -fin, fin)
        out[0, i], out[1, i], out[2, i] = rudder, stern, rpm
