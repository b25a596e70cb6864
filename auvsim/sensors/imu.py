"""IMU (specific force and angular rate in body FRD) and depth (pressure) sensor models.

IMU error model per axis: measurement = truth + turn-on bias + b(t) + white
noise, with b(t) a first-order Gauss–Markov bias instability (stationary σ,
correlation time τ). Figures are given in the units of data sheets and
converted here: ARW [deg/√h] -> white σ = ARW·(π/180)/60/√dt [rad/s];
VRW [m/s/√h] -> σ = VRW/60/√dt [m/s²]; biases in deg/h and mg (1 mg = 9.80665e-3 m/s²).
The IMU sits at a lever arm r from CO: f = f_CO + ω̇ × r + ω × (ω × r).

Presets (representative of their class, not of one product):
- navigation_fog (Phins-class FOG INS): gyro ARW 0.0025 deg/√h, bias
  instability 0.005 deg/h, turn-on 0.01 deg/h; accel VRW 0.01 m/s/√h, bias
  instability 0.01 mg, turn-on 0.05 mg.
- tactical (tactical-grade MEMS/FOG): gyro 0.1 deg/√h, 1 deg/h, 5 deg/h;
  accel 0.05 m/s/√h, 0.05 mg, 1 mg.
- consumer_mems: gyro 0.6 deg/√h, 10 deg/h, 1000 deg/h; accel 0.1 m/s/√h,
  0.1 mg, 30 mg.
Bias-instability correlation time: 300 s for all presets.
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np

from auvsim import frames
from auvsim.frames_jit import point_specific_force
from auvsim.rng import BlockNormals, generators
from auvsim.sensors.common import (
    NO_FIELD,
    NO_FIELD_6,
    NO_FIELD_33,
    Sensor,
    SensorConfigError,
    Tap,
    check_number,
    periodic_steps,
)

MG = 9.80665e-3  # m/s² per milli-g


@dataclasses.dataclass(frozen=True)
class IMUConfig:
    """IMU figures in data-sheet units; lever arm in body FRD [m]."""

    rate_hz: float = 100.0
    gyro_arw_deg_rth: float = 0.0025
    gyro_bias_instability_degph: float = 0.005
    gyro_turn_on_bias_degph: float = 0.01
    accel_vrw_mps_rth: float = 0.01
    accel_bias_instability_mg: float = 0.01
    accel_turn_on_bias_mg: float = 0.05
    bias_correlation_s: float = 300.0
    lever_arm_m: tuple = (0.0, 0.0, 0.0)
    ideal: bool = False  # True: no noise and no bias
    increments: bool = False  # also store delta_angle_rad and delta_velocity_mps (see IMU)

    def validate(self) -> "IMUConfig":
        check_number(self.rate_hz, "imu.rate_hz", 0, 10000, lo_open=True)
        for f in (
            "gyro_arw_deg_rth",
            "gyro_bias_instability_degph",
            "gyro_turn_on_bias_degph",
            "accel_vrw_mps_rth",
            "accel_bias_instability_mg",
            "accel_turn_on_bias_mg",
        ):
            check_number(getattr(self, f), f"imu.{f}", 0)
        check_number(self.bias_correlation_s, "imu.bias_correlation_s", 0, lo_open=True)
        if len(self.lever_arm_m) != 3:
            raise SensorConfigError("imu.lever_arm_m: needs 3 values")
        for i, x in enumerate(self.lever_arm_m):
            check_number(x, f"imu.lever_arm_m[{i}]")
        return self


IMU_PRESETS = {
    "navigation_fog": IMUConfig(),
    "tactical": IMUConfig(
        gyro_arw_deg_rth=0.1,
        gyro_bias_instability_degph=1.0,
        gyro_turn_on_bias_degph=5.0,
        accel_vrw_mps_rth=0.05,
        accel_bias_instability_mg=0.05,
        accel_turn_on_bias_mg=1.0,
    ),
    "consumer_mems": IMUConfig(
        gyro_arw_deg_rth=0.6,
        gyro_bias_instability_degph=10.0,
        gyro_turn_on_bias_degph=1000.0,
        accel_vrw_mps_rth=0.1,
        accel_bias_instability_mg=0.1,
        accel_turn_on_bias_mg=30.0,
    ),
}


class IMU(Sensor):
    """An IMU on each of N vehicles; seeds: one per vehicle (batch-independent streams).

    With config.increments it also gives what strapdown IMUs output: over each interval from
    sample k−1 to k, the rotation increment delta_angle_rad (rotation vector of C_b(k−1)b(k),
    coning included) and the specific-force integral delta_velocity_mps = C_b(k−1)ᵀ(v_k − v_k−1
    − g·Δt) of the IMU point, both in the body frame at k−1 (row 0: NaN, no interval yet). They are
    exact for the simulated motion, so a strapdown integration of them reproduces it; errors: the
    rate and specific-force errors of sample k−1 times Δt.
    """

    VEHICLE_BLOCK = 16  # vehicles per block in result()

    def __init__(self, config: IMUConfig, seeds, gravity: float = 9.81):
        self.config = c = config.validate()
        self.g = gravity
        self.r = np.asarray(c.lever_arm_m, float)
        self.n = len(seeds)
        dt = 1.0 / c.rate_hz
        on = not c.ideal
        d2r = np.pi / 180
        self.sig_gyro = on * c.gyro_arw_deg_rth * d2r / 60 / np.sqrt(dt)  # rad/s
        self.sig_acc = on * c.accel_vrw_mps_rth / 60 / np.sqrt(dt)  # m/s²
        self.bi_gyro = on * c.gyro_bias_instability_degph * d2r / 3600  # rad/s
        self.bi_acc = on * c.accel_bias_instability_mg * MG  # m/s²
        self.phi = np.exp(-dt / c.bias_correlation_s)
        self.rngs = generators(seeds, "imu_noise")
        z = np.stack([g.standard_normal(12) for g in generators(seeds, "imu_bias")])
        self.turn_on_gyro = on * c.gyro_turn_on_bias_degph * d2r / 3600 * z[:, :3]
        self.turn_on_acc = on * c.accel_turn_on_bias_mg * MG * z[:, 3:6]
        self.b0_gyro = self.bi_gyro * z[:, 6:9]  # start in the stationary distribution
        self.b0_acc = self.bi_acc * z[:, 9:12]
        self._cap, self._i, self._buf = 0, 0, None
        self._prev = None  # (q_nb, IMU-point velocity NED, time) of the last sample (increments)
        self._g_ned = np.array([0.0, 0.0, gravity])  # gravity, NED [m/s²]

    def steps(self, dt: float, n_steps: int) -> np.ndarray:
        ks = periodic_steps(self.config.rate_hz, dt, n_steps, "imu.rate_hz")
        self._cap = int(np.count_nonzero(ks <= n_steps))  # the run samples these; storage is preallocated
        return ks

    def sample(self, k, world, ev, pos_ned, q_nb) -> None:
        """Keep the true motion in preallocated arrays; errors are added for all samples at once in result()."""
        if self._buf is None or self._i == len(self._buf["t"]):
            self._grow(max(self._cap, 1) if self._buf is None else 2 * len(self._buf["t"]))
        b, i = self._buf, self._i
        b["t"][i] = ev.time_s
        b["nu_dot"][i] = ev.nu_dot
        b["v"][i] = ev.v_b
        b["w"][i] = ev.w_b
        b["down"][i] = ev.C_nb[:, 2, :]
        if self.config.increments:
            v_imu = frames.apply(ev.C_nb, ev.v_b + frames.cross(ev.w_b, np.broadcast_to(self.r, ev.w_b.shape)))
            if self._prev is None:
                b["dth"][i] = b["dv"][i] = np.nan
            else:
                q0, v0, t0 = self._prev
                b["dth"][i] = _relative_rotvec(q0, q_nb)
                C0 = frames.quat_to_rotmat(q0)
                b["dv"][i] = frames.apply_T(C0, v_imu - v0 - self._g_ned * (ev.time_s - t0))
            self._prev = (np.array(q_nb, float), v_imu, ev.time_s)
        self._i += 1

    def tap(self, world=None):
        """For compiled stepping (World.advance): the evaluation tap (time [K], no position, ν̇
        [K,N,6], v_b, w_b [K,N,3], C_nb's third row [K,N,3]) preallocated for every sample of the
        run, or None when a sample needs more than a copy of the dynamics (increments).
        `tapped(k)`: rows 0..k-1 are written."""
        if self.config.increments:
            return None
        if self._buf is None:
            self._grow(max(self._cap, 1))
        b = self._buf
        return Tap(b["t"], NO_FIELD, b["nu_dot"], b["v"], b["w"], b["down"], NO_FIELD_33)

    def tapped(self, k: int) -> None:
        self._i = k

    def _grow(self, size: int) -> None:
        n = self.n
        new = {
            "t": np.empty(size),
            "nu_dot": np.empty((size, n, 6)),
            "v": np.empty((size, n, 3)),
            "w": np.empty((size, n, 3)),
            "down": np.empty((size, n, 3)),
        }
        if self.config.increments:
            new["dth"], new["dv"] = np.empty((size, n, 3)), np.empty((size, n, 3))
        if self._buf is not None:
            for key, arr in self._buf.items():
                new[key][: self._i] = arr[: self._i]
        self._buf = new

    def _gauss_markov(self, z: np.ndarray, b0: np.ndarray, sigma: float) -> np.ndarray:
        """b_k = φ b_(k−1) + σ √(1−φ²) z_k along axis 0, from b0 [N, 3]."""
        if sigma == 0:
            return np.zeros_like(z)
        u = sigma * np.sqrt(1 - self.phi**2) * z
        zi = self.phi * b0
        return first_order_filter(np.ascontiguousarray(u), np.ascontiguousarray(zi), -self.phi)

    def result(self) -> dict:
        """time_s [K]; specific_force_mps2, angular_rate_radps and their true values [K, N, 3], body FRD.
        The noise is drawn at the first call; the result is kept (the buffers released)."""
        if getattr(self, "_result", None) is not None:
            return self._result
        first, stop = 0, self.n
        if self._buf is None:
            self._grow(1)
        K = self._i
        shape = (K, max(0, stop - first), 3)
        out = {
            "time_s": self._buf["t"][:K].copy(),
            "specific_force_mps2": np.empty(shape),
            "angular_rate_radps": np.empty(shape),
            "true_specific_force_mps2": np.empty(shape),
            "true_angular_rate_radps": self._buf["w"][:K, first:stop].copy(),
        }
        if self.config.increments:
            out["delta_angle_rad"], out["delta_velocity_mps"] = np.empty(shape), np.empty(shape)
        # vehicles in blocks (a large batch needs no full-size temporaries); each vehicle's noise
        # from its own stream, so the numbers do not depend on the block size
        for s in range(first, stop, self.VEHICLE_BLOCK):
            c = slice(s, min(stop, s + self.VEHICLE_BLOCK))
            o = slice(c.start - first, c.stop - first)  # the block's place in out
            nu_dot, v, w, down = (self._buf[key][:K, c] for key in ("nu_dot", "v", "w", "down"))
            f_true = np.empty(w.shape)
            point_specific_force(nu_dot, v, w, down, self.r, self.g, f_true)
            z = np.stack([g.standard_normal((K, 12)) for g in self.rngs[c]], axis=1)  # [K, n_c, 12]
            b_gyro = self._gauss_markov(z[..., 6:9], self.b0_gyro[c], self.bi_gyro)
            b_acc = self._gauss_markov(z[..., 9:12], self.b0_acc[c], self.bi_acc)
            out["specific_force_mps2"][:, o] = f_true + self.turn_on_acc[c] + b_acc + self.sig_acc * z[..., 3:6]
            out["angular_rate_radps"][:, o] = w + self.turn_on_gyro[c] + b_gyro + self.sig_gyro * z[..., :3]
            out["true_specific_force_mps2"][:, o] = f_true
            if self.config.increments:
                h = np.diff(out["time_s"], prepend=np.nan)[:, None, None]
                err_w = out["angular_rate_radps"][:, o] - w
                err_f = out["specific_force_mps2"][:, o] - f_true
                out["delta_angle_rad"][:, o] = self._buf["dth"][:K, c] + np.roll(err_w, 1, axis=0) * h
                out["delta_velocity_mps"][:, o] = self._buf["dv"][:K, c] + np.roll(err_f, 1, axis=0) * h
        self._buf, self._i = None, 0  # release the buffers (large batches: hundreds of MB)
        self._result = out
        return out


@dataclasses.dataclass(frozen=True)
class DepthSensorConfig:
    """Pressure depth sensor: white noise σ [m] and constant bias [m] at rate_hz; lever arm FRD [m]."""

    rate_hz: float = 10.0
    noise_m: float = 0.05
    bias_m: float = 0.0
    lever_arm_m: tuple = (0.0, 0.0, 0.0)
    ideal: bool = False

    def validate(self) -> "DepthSensorConfig":
        check_number(self.rate_hz, "depth.rate_hz", 0, 1000, lo_open=True)
        check_number(self.noise_m, "depth.noise_m", 0)
        check_number(self.bias_m, "depth.bias_m")
        if len(self.lever_arm_m) != 3:
            raise SensorConfigError("depth.lever_arm_m: needs 3 values")
        return self


class DepthSensor(Sensor):
    """Depth (NED z of the sensor) on each of N vehicles."""

    def __init__(self, config: DepthSensorConfig, seeds):
        self.config = c = config.validate()
        self.r = np.asarray(c.lever_arm_m, float)
        self.sigma = 0.0 if c.ideal else c.noise_m
        self.bias = 0.0 if c.ideal else c.bias_m
        self.normals = BlockNormals(generators(seeds, "depth"), 1)
        self.n = len(seeds)
        self._cap, self._i = 0, 0
        self._t = self._pos = self._down = None
        self._noise = None

    def steps(self, dt: float, n_steps: int) -> np.ndarray:
        ks = periodic_steps(self.config.rate_hz, dt, n_steps, "depth.rate_hz")
        self._cap = int(np.count_nonzero(ks <= n_steps))
        return ks

    def _buffers(self):
        if self._t is None:
            k = max(self._cap, 1)
            self._t, self._pos, self._down = np.empty(k), np.empty((k, self.n, 3)), np.empty((k, self.n, 3))
        elif self._i == len(self._t):  # more samples than steps() planned
            self._t = np.concatenate([self._t, np.empty_like(self._t)])
            self._pos = np.concatenate([self._pos, np.empty_like(self._pos)])
            self._down = np.concatenate([self._down, np.empty_like(self._down)])

    def sample(self, k, world, ev, pos_ned, q_nb) -> None:
        """Keep time, position and C_nb's third row; depth and noise for all samples in result()."""
        self._buffers()
        self._t[self._i] = ev.time_s
        self._pos[self._i] = pos_ned
        self._down[self._i] = ev.C_nb[:, 2, :]
        self._i += 1

    def tap(self, world=None):
        """For compiled stepping (World.advance): the evaluation tap (time [K], pos_ned [K,N,3], no ν̇,
        v_b or w_b, C_nb's third row [K,N,3]) preallocated for every sample. `tapped(k)`: rows 0..k-1
        are written."""
        self._buffers()
        return Tap(self._t, self._pos, NO_FIELD_6, NO_FIELD, NO_FIELD, self._down, NO_FIELD_33)

    def tapped(self, k: int) -> None:
        self._i = k

    def result(self) -> dict:
        """time_s [K]; depth_m and true_depth_m [K, N] (NED z, m). The noise is drawn at the first
        call; the result is kept."""
        if getattr(self, "_result", None) is not None:
            return self._result
        self._buffers()
        k = self._i
        z_true = self._pos[:k, :, 2] + (self._down[:k] * self.r).sum(axis=2)
        if self._noise is None:  # drawn once for all vehicles, each from its own stream
            self._noise = np.array([self.normals()[:, 0] for _ in range(k)]).reshape(k, self.n)
        out = {
            "time_s": self._t[:k].copy(),
            "depth_m": z_true + self.bias + self.sigma * self._noise,
            "true_depth_m": z_true,
        }
        self._result = out
        return out


def _relative_rotvec(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Rotation vectors [N, 3] of q0⁻¹ ⊗ q1 ([N, 4] each, [w, x, y, z]): the rotation from frame 0 to
    frame 1 expressed in frame 0 (angles below π)."""
    w0, v0 = q0[:, :1], q0[:, 1:]
    w1, v1 = q1[:, :1], q1[:, 1:]
    w = w0 * w1 + np.sum(v0 * v1, axis=1, keepdims=True)
    v = w0 * v1 - w1 * v0 - np.cross(v0, v1)
    sign = np.where(w < 0, -1.0, 1.0)  # the shorter way round
    w, v = w * sign, v * sign
    n = np.linalg.norm(v, axis=1, keepdims=True)
    scale = np.where(n > 1e-300, 2.0 * np.arctan2(n, w) / np.where(n > 1e-300, n, 1.0), 2.0)
    return v * scale


@numba.njit(cache=True, nogil=True)
def first_order_filter(u, zi, a1):
    """y_k = u_k + z, z ← u_k · 0 − y_k · a1 along axis 0 of u [K, ...], from the state zi [...]: the
    filter 1 / (1 + a1 q⁻¹) with the operations of scipy.signal.lfilter([1], [1, a1], u, axis=0, zi=zi)
    in their order (its direct form II transposed), so the same bits (tests/sensors/test_imu_depth.py) without
    importing scipy.signal (most of a second) in every generating process."""
    out = np.empty_like(u)
    flat_u = u.reshape(u.shape[0], -1)
    flat_y = out.reshape(u.shape[0], -1)
    z = zi.copy().reshape(-1)
    for k in range(flat_u.shape[0]):
        for j in range(flat_u.shape[1]):
            x = flat_u[k, j]
            y = z[j] + 1.0 * x
            flat_y[k, j] = y
            z[j] = x * 0.0 - y * a1
    return out
