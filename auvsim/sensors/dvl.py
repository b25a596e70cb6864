"""Doppler velocity log (bottom track): Janus beams ray-cast against the seabed, with errors and losses.

Frames: the DVL frame is fixed to the instrument; with zero mounting angles it
is aligned with the body FRD frame (z down, beams pointing down). C_bd rotates
DVL vectors into body FRD; the true C_bd includes a small misalignment that
the navigation side does not know. Beam i has unit vector
b_i = [sin θ cos ψ_i, sin θ sin ψ_i, cos θ] in the DVL frame and measures the
projection of the instrument's velocity over ground on it:

    y_i = (1 + s) · b_iᵀ v_d + bias_i + n_i (+ outlier),   v_d = C_bdᵀ (v_b + ω × r_dvl)

(vehicle velocity, positive along the beam; RDI's bottom velocity is −y).
A beam is valid when its ray hits the seabed at a slant range within
[min_range, max_range], at an incidence angle (between the beam and the
seabed normal) below the limit, and no loss model drops it. With three or
more valid beams the DVL reports the least-squares velocity in its own frame
and bottom lock; with four, also the error velocity.

Default noise: per-beam σ_b chosen so that the four-beam horizontal velocity
noise is 0.02 m/s: σ_x = σ_b / (√2 sin θ), so σ_b = 0.02·√2·sin 30° = 0.01414 m/s
(then σ_z = σ_b / (2 cos 30°) = 0.00816 m/s). For other geometries σ_b is
derived from (HᵀH)⁻¹ the same way.
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from auvsim import frames, jitcache, mujoco_c
from auvsim.rng import generators
from auvsim.sensors.common import NO_FIELD, Sensor, SensorConfigError, Tap, check_number, periodic_steps, steps_on_grid


def lstsq_stack(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Least-squares solutions x [G, n] of A [G, m, n] x = b [G, m], each the bits np.linalg.lstsq(A[g],
    b[g], rcond=None)[0] gives: numpy's own LAPACK gufunc (gelsd) called once on the stack (lstsq
    calls it on one matrix at a time). Falls back to that loop where numpy lacks the gufunc."""
    A, b = np.asarray(A, float), np.asarray(b, float)
    g, m, n = A.shape
    if g == 0:
        return np.empty((0, n))
    try:
        from numpy.linalg import _umath_linalg
    except ImportError:  # pragma: no cover - numpy's private module moved
        return np.array([np.linalg.lstsq(A[i], b[i], rcond=None)[0] for i in range(g)])
    rcond = np.finfo(float).eps * max(n, m)
    with np.errstate(call=_lstsq_failed, invalid="call", over="ignore", divide="ignore", under="ignore"):
        x = _umath_linalg.lstsq(A, b[..., None], rcond, signature="ddd->ddid")[0]
    return x[..., 0].copy()


@numba.njit(cache=True)
def cast_beams(ray_hfield, model, data, geom, origins, dirs, ranges, incidence_deg) -> None:
    """Ray-cast beams against the seabed heightfield: MuJoCo's mj_rayHfield (its address ray_hfield,
    mujoco_c) on the mjModel and mjData at addresses model and data, heightfield geom `geom`, from
    origins [K, 3] along unit directions dirs [K, nb, 3] (MuJoCo world frame); where a ray hits,
    ranges [K, nb] gets its slant range [m] and incidence_deg [K, nb] the angle between the beam and
    the seabed normal [deg] (left as they are where it misses)."""
    pnt, vec, normal = np.empty(3), np.empty(3), np.empty(3)
    for k in range(origins.shape[0]):
        for a in range(3):
            pnt[a] = origins[k, a]
        for b in range(dirs.shape[1]):
            for a in range(3):
                vec[a] = dirs[k, b, a]
            normal[0] = np.nan
            dist = mujoco_c.call_mj_ray_hfield(
                ray_hfield, model, data, geom, pnt.ctypes.data, vec.ctypes.data, normal.ctypes.data
            )
            if dist >= 0:
                if np.isnan(normal[0]):  # a MuJoCo whose mj_rayHfield has no normal argument
                    raise RuntimeError("mj_rayHfield wrote no surface normal: this MuJoCo is too old for auvsim")
                ranges[k, b] = dist
                cosi = abs(normal[0] * vec[0] + normal[1] * vec[1] + normal[2] * vec[2])
                incidence_deg[k, b] = math.degrees(math.acos(min(1.0, cosi)))


jitcache.depends_on(cast_beams, mujoco_c)  # it inlines mujoco_c's call of mj_rayHfield


def _lstsq_failed(err, flag):
    raise np.linalg.LinAlgError("SVD did not converge in Linear Least Squares")  # as np.linalg.lstsq says


def beam_matrix(beam_angle_deg: float, azimuths_deg) -> np.ndarray:
    """H [n_beams, 3]: beam unit vectors in the DVL frame (rows)."""
    th = np.deg2rad(beam_angle_deg)
    az = np.deg2rad(np.asarray(azimuths_deg, float))
    return np.column_stack([np.sin(th) * np.cos(az), np.sin(th) * np.sin(az), np.full(az.shape, np.cos(th))])


def beam_geometry(config: "DVLConfig") -> tuple[np.ndarray, np.ndarray]:
    """The nominal beam unit vectors in body FRD [n_beams, 3] (rows C_bd b_i) and the DVL's lever arm
    [3] (m, body FRD) of a DVLConfig; the misalignment, unknown to navigation, is not in them."""
    H = beam_matrix(config.beam_angle_deg, config.beam_azimuths_deg)
    return H @ frames.rpy_deg_to_rotmat(config.mounting_rpy_deg).T, np.asarray(config.lever_arm_m, float)


@dataclasses.dataclass(frozen=True)
class Outage:
    """Beams (1-based indices, or 'all') lost for stamp times in [start_s, end_s)."""

    start_s: float
    end_s: float
    beams: tuple | str = "all"


@dataclasses.dataclass(frozen=True)
class BurstLoss:
    """Gilbert–Elliott loss per beam: a two-state Markov chain stepped once per ping."""

    p_good_to_bad: float = 0.01
    p_bad_to_good: float = 0.2
    loss_in_bad: float = 1.0
    loss_in_good: float = 0.0


@dataclasses.dataclass(frozen=True)
class DVLConfig:
    """DVL parameters (SI; angles in degrees; lever arm in body FRD)."""

    rate_hz: float = 1.0
    beam_angle_deg: float = 30.0
    beam_azimuths_deg: tuple = (45.0, 135.0, 225.0, 315.0)
    lever_arm_m: tuple = (0.0, 0.0, 0.0)
    mounting_rpy_deg: tuple = (0.0, 0.0, 0.0)  # nominal DVL -> body rotation
    misalignment_rpy_deg: tuple = (0.0, 0.0, 0.0)  # true mounting error, unknown to navigation
    min_range_m: float = 0.7
    max_range_m: float = 90.0
    max_incidence_deg: float = 60.0
    horizontal_noise_mps: float = 0.02  # sets the per-beam σ (see module doc)
    beam_noise_mps: float | None = None  # overrides the derived per-beam σ
    scale_factor: float = 0.0  # fractional, e.g. 0.002 = 0.2 %
    bias_mps: tuple | float = 0.0  # per beam, or one value for all
    latency_s: float = 0.0  # stamp = measurement time + latency (signed: < 0 is
    #                                               a DVL ahead of the reference, as on the Snapir)
    loss_probability: float = 0.0  # i.i.d. per beam and ping
    burst: BurstLoss | None = None
    outages: tuple = ()  # Outage entries
    outlier_probability: float = 0.0
    outlier_sigma_mps: float = 0.5
    axis_noise_mps: tuple = (0.0, 0.0, 0.0)  # extra per-axis velocity noise, DVL frame (x, y, z)
    axis_noise_tau_s: float = 0.0  # its correlation time: 0 white, > 0 Gauss–Markov
    ideal: bool = False  # True: no noise, scale, bias, misalignment,
    #                                               latency, outliers or random/burst loss

    def validate(self, duration_s: float | None = None) -> "DVLConfig":
        """Check every field; raises SensorConfigError naming it. Returns self."""
        check_number(self.rate_hz, "dvl.rate_hz", 0, 100, lo_open=True)
        check_number(self.beam_angle_deg, "dvl.beam_angle_deg", 0, 80, lo_open=True)
        az = np.asarray(self.beam_azimuths_deg, float)
        if az.ndim != 1 or len(az) < 3:
            raise SensorConfigError(f"dvl.beam_azimuths_deg: need at least 3 beams, got {len(np.atleast_1d(az))}")
        H = beam_matrix(self.beam_angle_deg, az)
        if np.linalg.matrix_rank(H) < 3:
            raise SensorConfigError("dvl.beam_azimuths_deg: the beams do not span 3-D velocity")
        for name in ("lever_arm_m", "mounting_rpy_deg", "misalignment_rpy_deg", "axis_noise_mps"):
            v = getattr(self, name)
            if len(v) != 3:
                raise SensorConfigError(f"dvl.{name}: needs 3 values, got {len(v)}")
            for i, x in enumerate(v):
                check_number(x, f"dvl.{name}[{i}]")
        for i, x in enumerate(self.axis_noise_mps):
            check_number(x, f"dvl.axis_noise_mps[{i}]", 0, 10)
        check_number(self.axis_noise_tau_s, "dvl.axis_noise_tau_s", 0, 1e6)
        check_number(self.min_range_m, "dvl.min_range_m", 0)
        check_number(self.max_range_m, "dvl.max_range_m", self.min_range_m, lo_open=True)
        check_number(self.max_incidence_deg, "dvl.max_incidence_deg", 0, 90, lo_open=True)
        check_number(self.horizontal_noise_mps, "dvl.horizontal_noise_mps", 0)
        if self.beam_noise_mps is not None:
            check_number(self.beam_noise_mps, "dvl.beam_noise_mps", 0)
        check_number(self.scale_factor, "dvl.scale_factor", -0.5, 0.5)
        bias = np.atleast_1d(np.asarray(self.bias_mps, float))
        if bias.size not in (1, len(az)):
            raise SensorConfigError(f"dvl.bias_mps: one value or one per beam ({len(az)}), got {bias.size}")
        for x in bias:
            check_number(float(x), "dvl.bias_mps")
        check_number(self.latency_s, "dvl.latency_s", -10, 10)
        check_number(self.loss_probability, "dvl.loss_probability", 0, 1)
        check_number(self.outlier_probability, "dvl.outlier_probability", 0, 1)
        check_number(self.outlier_sigma_mps, "dvl.outlier_sigma_mps", 0)
        if self.burst is not None:
            for f in dataclasses.fields(BurstLoss):
                check_number(getattr(self.burst, f.name), f"dvl.burst.{f.name}", 0, 1)
        for j, o in enumerate(self.outages):
            where = f"dvl.outages[{j}]"
            check_number(o.start_s, f"{where}.start_s", 0)
            check_number(o.end_s, f"{where}.end_s", o.start_s, lo_open=True)
            if duration_s is not None and o.start_s >= duration_s:
                raise SensorConfigError(f"{where}: starts at {o.start_s} s, after the run ends ({duration_s} s)")
            if duration_s is not None and o.end_s > duration_s + 1e-9:
                raise SensorConfigError(f"{where}: ends at {o.end_s} s, after the run ends ({duration_s} s)")
            if o.beams != "all":
                beams = tuple(o.beams)
                if not beams or any((not isinstance(b, (int, np.integer))) or b < 1 or b > len(az) for b in beams):
                    raise SensorConfigError(
                        f"{where}.beams: 1-based beam numbers in 1..{len(az)} or 'all', got {o.beams!r}"
                    )
        return self

    @property
    def n_beams(self) -> int:
        return len(self.beam_azimuths_deg)

    def beam_sigma(self) -> float:
        """Per-beam white-noise σ [m/s] (0 when ideal)."""
        if self.ideal:
            return 0.0
        if self.beam_noise_mps is not None:
            return float(self.beam_noise_mps)
        H = beam_matrix(self.beam_angle_deg, self.beam_azimuths_deg)
        cov = np.linalg.inv(H.T @ H)  # per unit beam variance
        return self.horizontal_noise_mps / math.sqrt(0.5 * (cov[0, 0] + cov[1, 1]))


#: DVL error terms that may differ per vehicle (DVL(per_vehicle=...), drawn per trajectory
#: from [min, max] ranges of the dataset configuration)
PER_VEHICLE_KEYS = ("latency_s", "lever_arm_m", "misalignment_rpy_deg", "scale_factor", "axis_noise_mps")


class _State:
    """The part of a dynamics evaluation a DVL measurement reads (arrays [N, ...], FRD/NED)."""

    def __init__(self, C_nb, v_b, w_b):
        self.C_nb, self.v_b, self.w_b = C_nb, v_b, w_b


class DVL(Sensor):
    """A DVL on each of a world's N vehicles; seeds: one per vehicle (batch-independent).

    per_vehicle: optional list of N dicts overriding the error terms of PER_VEHICLE_KEYS for
    each vehicle (e.g. drawn per trajectory); latency_range_s: (lo, hi) bounds the schedule uses
    to choose which pings lie in the run (default: the vehicles' own latencies), so that a
    vehicle's pings do not depend on the others in its batch."""

    def __init__(
        self, config: DVLConfig, seeds, per_vehicle: list[dict] | None = None, latency_range_s: tuple | None = None
    ):
        self.config = config.validate()
        c = config
        self.H = beam_matrix(c.beam_angle_deg, c.beam_azimuths_deg)
        self.nb = len(c.beam_azimuths_deg)
        self.C_bd_nominal = frames.rpy_deg_to_rotmat(c.mounting_rpy_deg)
        self.rngs = generators(seeds, "dvl")
        self.n = n = len(self.rngs)
        pv = per_vehicle if per_vehicle is not None else [{}] * n
        if len(pv) != n:
            raise SensorConfigError(f"dvl: need one per-vehicle entry per vehicle ({n}), got {len(pv)}")
        for j, d in enumerate(pv):
            bad = sorted(set(d) - set(PER_VEHICLE_KEYS))
            if bad:
                raise SensorConfigError(f"dvl: per-vehicle key(s) {bad} unknown (known: {list(PER_VEHICLE_KEYS)})")
            if d:
                dataclasses.replace(
                    c, **{k: (tuple(v) if k != "latency_s" and k != "scale_factor" else v) for k, v in d.items()}
                ).validate()
        get = lambda key: [d.get(key, getattr(c, key)) for d in pv]  # noqa: E731
        ideal = c.ideal
        mis = np.zeros((n, 3)) if ideal else np.asarray(get("misalignment_rpy_deg"), float)
        #: true DVL -> body rotation per vehicle [N, 3, 3] (nominal mounting times misalignment)
        self.C_bd_true = np.stack([self.C_bd_nominal @ frames.rpy_deg_to_rotmat(m) for m in mis])
        self.r_dvl = np.asarray(get("lever_arm_m"), float).reshape(n, 3)
        self.sigma = c.beam_sigma()
        self.scale = np.zeros(n) if ideal else np.asarray(get("scale_factor"), float)
        self.axis_sigma = np.zeros((n, 3)) if ideal else np.asarray(get("axis_noise_mps"), float).reshape(n, 3)
        self.axis_state = np.zeros((n, 3))
        bias = np.broadcast_to(np.asarray(c.bias_mps, float), (self.nb,))
        self.bias = np.zeros(self.nb) if ideal else bias.copy()
        self.latency = np.zeros(n) if ideal else np.asarray(get("latency_s"), float)
        if latency_range_s is None or ideal:
            latency_range_s = (float(self.latency.min()), float(self.latency.max()))
        self.latency_range_s = (float(latency_range_s[0]), float(latency_range_s[1]))
        if self.latency.min() < self.latency_range_s[0] - 1e-9 or self.latency.max() > self.latency_range_s[1] + 1e-9:
            raise SensorConfigError(f"dvl.latency_s: vehicle latencies outside the range {self.latency_range_s}")
        self.burst_bad = np.zeros((n, self.nb), bool)
        # null vector of Hᵀ for the 4-beam error velocity
        if self.nb == 4:
            _, _, vt = np.linalg.svd(self.H.T)
            nvec = vt[-1]
            self.err_vec = nvec * np.sign(nvec[0]) / math.cos(math.radians(c.beam_angle_deg))
        else:
            self.err_vec = None
        self._records: dict | None = None  # all vehicles' pings, once made
        self._buf, self._i, self._world = None, 0, None

    # -------------------------------------------------------------- schedule
    def steps(self, dt: float, n_steps: int) -> np.ndarray:
        """Measurement and stamp steps of every ping within the run (checks the outage
        windows against the run's duration first)."""
        self.config.validate(duration_s=n_steps * dt)
        stamps = periodic_steps(self.config.rate_hz, dt, n_steps, "dvl.rate_hz") * dt
        # a ping is kept when the instants it measures lie inside the run for any latency of the
        # range (latency < 0: the measurement refers to a later instant than its stamp, so the
        # last pings are dropped)
        lo, hi = self.latency_range_s
        stamps = stamps[(stamps - hi >= -1e-9) & (stamps - lo <= n_steps * dt + 1e-9)]
        self.k_stamp = steps_on_grid(stamps, dt, "dvl.rate_hz")
        k_meas = steps_on_grid(stamps[:, None] - self.latency[None, :], dt, "dvl.latency_s")  # [pings, N]
        self.dt = dt
        self.k_meas = k_meas
        self._steps = np.union1d(k_meas.ravel(), self.k_stamp)
        self._steps_run = self._steps[self._steps <= n_steps]
        self._buf, self._i = None, 0
        return self._steps

    # -------------------------------------------------------------- sampling
    # A ping has two parts: the measurement of each vehicle at measured_at = stamp − latency and
    # the truth labels at its stamp. Sampling keeps the state at those steps (time, position,
    # ν̇, v_b, w_b, C_nb of every vehicle, in a buffer World.advance can also fill: `tap`); the
    # pings are computed from it in `result`, in stamp order, each vehicle's noise from its own
    # stream in its own order, so the numbers are those of measuring during the run.
    def _buffers(self, world):
        if world.seabed is None:
            raise SensorConfigError("dvl: the world has no seabed to bottom-track (World(seabed=...))")
        self._world = world
        if self._buf is None:
            k, n = max(len(self._steps_run), 1), self.n
            self._buf = Tap(
                time=np.empty(k),
                pos_ned=np.empty((k, n, 3)),
                nu_dot=np.empty((k, n, 6)),
                v_b=np.empty((k, n, 3)),
                w_b=np.empty((k, n, 3)),
                down=NO_FIELD,
                C_nb=np.empty((k, n, 3, 3)),
            )
        return self._buf

    def sample(self, k: int, world, ev, pos_ned, q_nb) -> None:
        """Keep the state at step k (one of `steps`); the pings are computed in `result`."""
        t, pos, nu_dot, v, w, _, C = self._buffers(world)
        i = self._i
        t[i], pos[i], nu_dot[i], v[i], w[i], C[i] = ev.time_s, pos_ned, ev.nu_dot, ev.v_b, ev.w_b, ev.C_nb
        self._i += 1

    def tap(self, world):
        """For compiled stepping (World.advance): the evaluation tap (time [K], pos_ned [K,N,3], ν̇
        [K,N,6], v_b, w_b [K,N,3], no third row, C_nb [K,N,3,3]) for every step of `steps` in the
        run. `tapped(k)`: rows 0..k-1 are written."""
        return self._buffers(world)

    def tapped(self, k: int) -> None:
        self._i = k

    def _pings(self, sel: np.ndarray) -> dict:
        """The pings of the vehicles `sel` (indices) whose steps were all sampled, from the kept states,
        in stamp order: time_s [pings], the other arrays [pings, len(sel), ...] ({} when none). Each
        vehicle's noise is drawn ping by ping from its own stream."""
        if self._buf is None or self._i == 0:
            return {}
        t, pos, nu_dot, v, w, _, C = self._buf
        sampled = self._steps_run[: self._i]  # sorted
        # per ping: each vehicle's measurement step, then the stamp; a ping is made when all were reached
        steps = np.concatenate([self.k_meas, self.k_stamp[:, None]], axis=1)
        rows = np.minimum(np.searchsorted(sampled, steps), len(sampled) - 1)
        whole = np.all(sampled[rows] == steps, axis=1)  # (the same pings for all vehicles)
        if not whole.any():
            return {}
        vs = np.asarray(sel)[None, :]
        rm, rs = rows[whole, :-1][:, sel], rows[whole, -1][:, None]  # [pings, len(sel)] and [pings, 1]
        ev = _State(C[rm, vs], v[rm, vs], w[rm, vs])
        stamps = self.k_stamp[whole] * self.dt
        rec = self._measure(self._world, ev, pos[rm, vs], stamps, self.k_meas[whole][:, sel] * self.dt, sel)
        rec["vdot_b_mps2"] = nu_dot[rs, vs, :3]  # the truth labels at the stamp (copies: fancy index)
        rec["a_inertial_b_mps2"] = nu_dot[rs, vs, :3] + frames.cross(w[rs, vs], v[rs, vs])
        rec["v_b_mps"] = v[rs, vs]
        return rec

    def _measure(self, world, ev, pos_ned, stamps, t_meas, sel) -> dict:
        """Measurements of the vehicles `sel` (indices) at P pings: the states `ev` (C_nb [P, M, 3, 3] body
        FRD -> NED, v_b [m/s] and w_b [rad/s] [P, M, 3] body FRD) and pos_ned [P, M, 3] (m, NED) of its
        M = len(sel) vehicles, stamped stamps [P] and measured at t_meas [P, M] [s]; time_s [P], the
        other arrays [P, M, ...] (fields.RECORD_FIELDS: units and frames). Elementwise products
        throughout (frames.apply): a vehicle's numbers depend neither on its batch nor on the pings
        computed with it."""
        if world.seabed is None:
            raise SensorConfigError("dvl: the world has no seabed to bottom-track (World(seabed=...))")
        c, nb = self.config, self.nb
        C_nb = ev.C_nb
        n_p, m_sel = C_nb.shape[:2]
        C_bd = self.C_bd_true[sel]
        r_dvl = self.r_dvl[sel]
        v_point = ev.v_b + frames.cross(ev.w_b, r_dvl)
        v_d = frames.apply_T(C_bd, v_point)
        beam_true = np.stack([v_d[..., 0] * h[0] + v_d[..., 1] * h[1] + v_d[..., 2] * h[2] for h in self.H], axis=-1)
        origin_ned = pos_ned + frames.apply(C_nb, r_dvl)
        # beam directions in body FRD, then NED [P, M, nb, 3]
        dirs_ned = np.stack(
            [frames.apply(C_nb, frames.apply(C_bd, np.broadcast_to(h, (m_sel, 3)))) for h in self.H], axis=-2
        )
        ranges = np.full((n_p * m_sel, nb), np.nan)
        incid = np.full((n_p * m_sel, nb), np.nan)
        cast_beams(
            mujoco_c.address("mj_rayHfield"),
            world.model._address,
            world.data._address,
            world.seabed_geom,
            np.ascontiguousarray(frames.ned_to_mj(origin_ned).reshape(-1, 3)),  # MuJoCo world frame
            np.ascontiguousarray(frames.ned_to_mj(dirs_ned).reshape(-1, nb, 3)),
            ranges,
            incid,
        )
        ranges, incid = ranges.reshape(n_p, m_sel, nb), incid.reshape(n_p, m_sel, nb)
        valid = (ranges >= c.min_range_m) & (ranges <= c.max_range_m) & (incid <= c.max_incidence_deg)
        y = (1 + self.scale[sel, None]) * beam_true + self.bias
        # losses and noise, per vehicle from its own stream, ping after ping
        phi = math.exp(-1.0 / (c.rate_hz * c.axis_noise_tau_s)) if c.axis_noise_tau_s > 0 else 0.0
        axis_noise = self.axis_sigma[sel].any(axis=1)
        white_only = c.ideal or not (c.loss_probability > 0 or c.burst is not None or c.outlier_probability > 0)
        for i, v in enumerate(sel):
            g = self.rngs[v]
            if white_only and not axis_noise[i]:  # one draw for all pings: the same numbers as one per ping
                if self.sigma > 0:
                    y[:, i] += self.sigma * g.standard_normal((n_p, nb))
                continue
            for p in range(n_p):
                yp = y[p, i]
                if self.sigma > 0:
                    yp += self.sigma * g.standard_normal(nb)
                lost = np.zeros(nb, bool)  # (not ideal here: an ideal DVL draws nothing more)
                if c.loss_probability > 0:
                    lost |= g.random(nb) < c.loss_probability
                if c.burst is not None:
                    bst = c.burst
                    u = g.random(nb)
                    bad = self.burst_bad[v]
                    self.burst_bad[v] = np.where(bad, u >= bst.p_bad_to_good, u < bst.p_good_to_bad)
                    p_loss = np.where(self.burst_bad[v], bst.loss_in_bad, bst.loss_in_good)
                    lost |= g.random(nb) < p_loss
                if c.outlier_probability > 0:
                    spikes = g.random(nb) < c.outlier_probability
                    yp += spikes * c.outlier_sigma_mps * g.standard_normal(nb)
                if axis_noise[i]:
                    # per-axis noise in the DVL frame (white, or first-order Gauss–Markov with
                    # correlation time axis_noise_tau_s), seen by every beam along its direction
                    w = g.standard_normal(3)
                    self.axis_state[v] = phi * self.axis_state[v] + math.sqrt(1 - phi * phi) * self.axis_sigma[v] * w
                    yp += self.H @ self.axis_state[v]
                valid[p, i] &= ~lost
        for o in c.outages:
            during = (o.start_s - 1e-9 <= stamps) & (stamps < o.end_s - 1e-9)
            beams = slice(None) if o.beams == "all" else [b - 1 for b in o.beams]
            hit = valid[during]
            hit[..., beams] = False
            valid[during] = hit
        v_hat = np.full((n_p, m_sel, 3), np.nan)
        err = np.full((n_p, m_sel), np.nan)
        counts = valid.sum(-1)
        for m_valid in range(3, nb + 1):  # the pings with m_valid beams, solved together
            at = np.nonzero(counts == m_valid)
            if at[0].size:
                k = at[0].size
                Hs = np.broadcast_to(self.H, (k, nb, 3))[valid[at]].reshape(k, m_valid, 3)
                v_hat[at] = lstsq_stack(Hs, y[at][valid[at]].reshape(k, m_valid))
        if self.err_vec is not None:
            for p, i in zip(*np.nonzero(counts == nb)):  # one product at a time: the bits of err_vec @ y
                err[p, i] = self.err_vec @ y[p, i]
        altitude = world.seabed.altitude(origin_ned)
        return {
            "time_s": np.array(stamps, float),
            "measured_at_s": np.array(np.broadcast_to(np.asarray(t_meas, float), (n_p, m_sel))),
            "beam_velocity_mps": np.where(valid, y, np.nan),
            "beam_range_m": np.where(valid, ranges, np.nan),
            "beam_valid": valid,
            "velocity_dvl_mps": v_hat,
            "velocity_body_mps": frames.apply(np.broadcast_to(self.C_bd_nominal, C_nb.shape), v_hat),
            "bottom_lock": counts >= 3,
            "error_velocity_mps": err,
            "true_velocity_dvl_mps": v_d,
            "altitude_m": altitude,
        }

    def result(self) -> dict:
        """The pings as arrays [pings, N, ...] (time_s as [pings]; measured_at_s [pings, N],
        since each vehicle may have its own latency). The pings (and their noise) are made at the
        first call and kept."""
        if self._records is None:
            self._records = self._pings(np.arange(self.n))
        return {k: v.copy() for k, v in self._records.items()}
