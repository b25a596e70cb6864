"""Surface waves: linear (Airy) deep-water wave kinematics and the forces they put on a vehicle.

The sea surface is a sum of M regular components drawn from a
Pierson–Moskowitz (Bretschneider) spectrum with significant height Hs and
peak period Tp, travelling in directions spread around a mean direction, with
random phases. Component j has amplitude a_j [m], angular frequency ω_j
[rad/s], deep-water wavenumber k_j = ω_j²/g [1/m], direction β_j (travels
towards, from north) and phase φ_j. At NED position (x, y, depth z ≥ 0) and
time t, with θ_j = k_j (x cos β_j + y sin β_j) − ω_j t + φ_j:

    surface elevation (up)    η = Σ a_j cos θ_j
    horizontal velocity       u = Σ a_j ω_j e^{−k_j z} cos θ_j · [cos β_j, sin β_j]
    vertical velocity (down)  w = −Σ a_j ω_j e^{−k_j z} sin θ_j
    acceleration ∂/∂t         ∂u/∂t = Σ a_j ω_j² e^{−k_j z} sin θ_j · [cos β_j, sin β_j],
                              ∂w/∂t = Σ a_j ω_j² e^{−k_j z} cos θ_j

Forces (long-wave approximation: the flow is evaluated at the body origin
CO, valid while the hull is short against the wavelength, k·L ≲ 1): the
orbital velocity enters the hydrodynamics as part of the water velocity (so
damping, lift and fins see the relative flow), and the fluid acceleration
a_f (NED) adds the Froude–Krylov force ρ∇·a_f at the centre of buoyancy and
the added-mass term M_A·[C_nbᵀ a_f, 0] (the part of M_A ν̇_r that a
time-varying flow contributes). A neutrally buoyant vehicle therefore follows
the orbital motion. Above the surface (z < 0) the field is evaluated at z = 0.
"""

from __future__ import annotations

import dataclasses
from collections import namedtuple

import numba
import numpy as np

from auvsim import jitcache
from auvsim.frames_jit import mj_body_rotation
from auvsim.rng import generators, vehicle_seeds


@dataclasses.dataclass(frozen=True)
class WaveConfig:
    """A wave field: significant height Hs [m] (0: calm), peak period Tp [s],
    mean direction the waves travel towards [deg from north], uniform spread of
    component directions ± spread_deg, number of components, and the frequency
    range as multiples of the peak frequency."""

    significant_height_m: float = 0.0
    peak_period_s: float = 6.0
    direction_deg: float = 0.0
    spread_deg: float = 30.0
    components: int = 24
    band: tuple[float, float] = (0.7, 3.0)

    def __post_init__(self):
        if not np.isfinite(self.significant_height_m) or not 0 <= self.significant_height_m <= 20:
            raise ValueError(f"waves.significant_height_m must be in [0, 20] m, got {self.significant_height_m}")
        if not np.isfinite(self.peak_period_s) or not 1 <= self.peak_period_s <= 30:
            raise ValueError(f"waves.peak_period_s must be in [1, 30] s, got {self.peak_period_s}")
        if not np.isfinite(self.direction_deg):
            raise ValueError(f"waves.direction_deg must be finite, got {self.direction_deg}")
        if not np.isfinite(self.spread_deg) or not 0 <= self.spread_deg <= 180:
            raise ValueError(f"waves.spread_deg must be in [0, 180], got {self.spread_deg}")
        if int(self.components) != self.components or not 1 <= self.components <= 1000:
            raise ValueError(f"waves.components must be an integer in [1, 1000], got {self.components}")
        lo, hi = self.band
        if not (0 < lo < 1 < hi <= 10):
            raise ValueError(
                f"waves.band must satisfy 0 < lo < 1 < hi <= 10 (multiples of the peak frequency), got {self.band}"
            )


def pierson_moskowitz(omega, hs_m: float, tp_s: float):
    """Bretschneider / Pierson–Moskowitz spectrum S(ω) [m² s] for Hs [m] and Tp [s]."""
    wp = 2 * np.pi / tp_s
    omega = np.asarray(omega, float)
    return 5.0 / 16.0 * hs_m**2 * wp**4 / omega**5 * np.exp(-1.25 * (wp / omega) ** 4)


class WaveField:
    """Wave kinematics for N vehicles, each with its own field (arrays [N, M]).

    configs: one WaveConfig per vehicle; seeds: one seed per vehicle (its field
    does not depend on the batch), or one seed from which per-vehicle seeds are
    derived; gravity [m/s²]. Component frequencies are drawn at random inside
    M equal bins of the band (no repeat period); amplitudes a_j = √(2 S(ω_j) Δω),
    scaled so that 4·√(Σ a_j²/2) = Hs exactly.

    Arrays [N, M] (a vehicle with fewer components has zero amplitudes): amp_m (m),
    omega (rad/s), k (1/m), phase (rad); dir_ne [N, M, 2] unit travel direction in
    the horizontal NED plane (north, east)."""

    def __init__(self, configs: list[WaveConfig], seeds=0, gravity: float = 9.81):
        self.configs = list(configs)
        n = len(self.configs)
        if np.isscalar(seeds) or isinstance(seeds, np.random.SeedSequence):
            seeds = vehicle_seeds(seeds, n)
        if len(seeds) != n:
            raise ValueError(f"need one wave seed per vehicle ({n}), got {len(seeds)}")
        m = max(c.components for c in self.configs)
        self.amp_m = np.zeros((n, m))
        self.omega = np.ones((n, m))
        self.k = np.zeros((n, m))
        self.dir_ne = np.zeros((n, m, 2))
        self.phase = np.zeros((n, m))
        for i, (c, rng) in enumerate(zip(self.configs, generators(seeds, "waves"))):
            mc = int(c.components)
            wp = 2 * np.pi / c.peak_period_s
            edges = np.linspace(c.band[0] * wp, c.band[1] * wp, mc + 1)
            dw = np.diff(edges)
            w = edges[:-1] + rng.uniform(0, 1, mc) * dw
            beta = np.deg2rad(c.direction_deg + rng.uniform(-c.spread_deg, c.spread_deg, mc))
            phase = rng.uniform(0, 2 * np.pi, mc)
            a = np.sqrt(2 * pierson_moskowitz(w, 1.0, c.peak_period_s) * dw)
            a *= c.significant_height_m / (4 * np.sqrt(np.sum(a**2) / 2))
            self.amp_m[i, :mc], self.omega[i, :mc], self.phase[i, :mc] = a, w, phase
            self.k[i, :mc] = w**2 / gravity
            self.dir_ne[i, :mc] = np.stack([np.cos(beta), np.sin(beta)], axis=1)
        self.active = bool(np.any(self.amp_m > 0))

    def _theta(self, pos_ned, t):
        pos = np.asarray(pos_ned, float)
        horiz = self.dir_ne[..., 0] * pos[:, None, 0] + self.dir_ne[..., 1] * pos[:, None, 1]
        return self.k * horiz - self.omega * t + self.phase

    def elevation(self, pos_ned, t: float) -> np.ndarray:
        """Surface elevation η [N] (m, positive up) above the vehicles' horizontal positions."""
        return np.sum(self.amp_m * np.cos(self._theta(pos_ned, t)), axis=1)

    def kinematics(self, pos_ned, t: float):
        """(orbital velocity [N, 3] NED m/s, its time derivative ∂/∂t [N, 3] NED m/s²) at
        positions pos_ned [N, 3] (m, NED) and time t [s]."""
        pos = np.asarray(pos_ned, float)
        th = self._theta(pos, t)
        depth = np.maximum(pos[:, 2], 0.0)[:, None]
        aw = self.amp_m * self.omega * np.exp(-self.k * depth)  # velocity amplitude [N, M]
        c, s = np.cos(th), np.sin(th)
        v = np.empty((len(pos), 3))
        a = np.empty((len(pos), 3))
        v[:, 0] = np.sum(aw * c * self.dir_ne[..., 0], axis=1)
        v[:, 1] = np.sum(aw * c * self.dir_ne[..., 1], axis=1)
        v[:, 2] = -np.sum(aw * s, axis=1)
        aww = aw * self.omega
        a[:, 0] = np.sum(aww * s * self.dir_ne[..., 0], axis=1)
        a[:, 1] = np.sum(aww * s * self.dir_ne[..., 1], axis=1)
        a[:, 2] = np.sum(aww * c, axis=1)
        return v, a


def wave_wrench(C_nb, a_fluid_ned, M_a, displaced_mass_kg: float, r_b_m) -> np.ndarray:
    """Wrench [N, 6] at CO in body FRD [N, N m] from the fluid acceleration a_fluid_ned [N, 3]
    (NED, m/s²): Froude–Krylov ρ∇·a_f at the centre of buoyancy r_b (FRD, m, from CO)
    plus the added-mass term M_A·[C_nbᵀ a_f, 0]."""
    a_b = np.einsum("nji,nj->ni", C_nb, a_fluid_ned)
    f_fk = displaced_mass_kg * a_b
    out = a_b @ np.asarray(M_a)[:, :3].T
    out[:, :3] += f_fk
    out[:, 3:] += np.cross(np.asarray(r_b_m, float), f_fk)
    return out


#: wave_step_kernel's arguments that stay the same for a World's life, by name (the compiled stepper
#: takes them so): whether waves are on; the WaveField's components (amp_m, omega, k, dir_ne, phase);
#: the vehicle's added mass M_a [6, 6], displaced mass m_disp [kg] and centre of buoyancy r_b [3] m;
#: the user's extra wrench FRD [N, 6]; the outputs water velocity NED [N, 3] and wrench [N, 6]
WaveStep = namedtuple("WaveStep", "active amp omega k dir_ne phase M_a m_disp r_b wrench_ext water_out wrench_out")


# error_model numpy: no check of each divisor for zero (a zero gives inf or NaN, which the
# divergence check reports), the same bits otherwise; about 3 % off a step (docs/benchmarks.md)
@numba.njit(cache=True, error_model="numpy")
def wave_step_kernel(
    qpos,
    qvel,
    t_mid,
    half_dt,
    amp,
    omega,
    k,
    dir_ne,
    phase,
    M_a,
    m_disp,
    r_b,
    current_ned,
    wrench_ext,
    water_out,
    wrench_out,
):
    """Compiled fast path of World's per-step wave update (same result as WaveField.kinematics and
    wave_wrench, tested to 1e-12). From MuJoCo's free-joint qpos/qvel of N vehicles at the step
    start (world NWU, body FLU), write the mid-step water velocity NED [N,3] (m/s) into
    water_out and the external wrench FRD at CO [N,6] (N, N m) into wrench_out."""
    n, m = amp.shape
    R = np.empty((3, 3))
    p = np.empty(3)
    ab = np.empty(3)
    f = np.empty(3)
    for i in range(n):
        mj_body_rotation(qpos, i, R)  # body FLU -> world NWU
        # mid-step position NED: pos + v_NED dt/2 (MuJoCo's world NWU flips y and z)
        p[0] = qpos[7 * i] + half_dt * qvel[6 * i]
        p[1] = -(qpos[7 * i + 1] + half_dt * qvel[6 * i + 1])
        p[2] = -(qpos[7 * i + 2] + half_dt * qvel[6 * i + 2])
        depth = max(p[2], 0.0)
        vx = vy = vz = ax = ay = az = 0.0
        for j in range(m):
            if amp[i, j] == 0.0:
                continue
            th = k[i, j] * (dir_ne[i, j, 0] * p[0] + dir_ne[i, j, 1] * p[1]) - omega[i, j] * t_mid + phase[i, j]
            aw = amp[i, j] * omega[i, j] * np.exp(-k[i, j] * depth)
            c, s = np.cos(th), np.sin(th)
            vx += aw * c * dir_ne[i, j, 0]
            vy += aw * c * dir_ne[i, j, 1]
            vz -= aw * s
            aww = aw * omega[i, j]
            ax += aww * s * dir_ne[i, j, 0]
            ay += aww * s * dir_ne[i, j, 1]
            az += aww * c
        water_out[i, 0] = current_ned[i, 0] + vx
        water_out[i, 1] = current_ned[i, 1] + vy
        water_out[i, 2] = current_ned[i, 2] + vz
        # fluid acceleration in body FRD at the step start: b = C_nbᵀ a = FLIP · Rᵀ (FLIP · a)
        bx = R[0, 0] * ax - R[1, 0] * ay - R[2, 0] * az
        by = -(R[0, 1] * ax - R[1, 1] * ay - R[2, 1] * az)
        bz = -(R[0, 2] * ax - R[1, 2] * ay - R[2, 2] * az)
        # ... and in the mid-step body axes C_mid = C_nb exp(S(φ)), φ = w_b dt/2 (FRD):
        # C_midᵀ a = b − c1 φ × b + c2 φ × (φ × b)  (Rodrigues, transposed)
        px, py, pz = half_dt * qvel[6 * i + 3], -half_dt * qvel[6 * i + 4], -half_dt * qvel[6 * i + 5]
        th2 = px * px + py * py + pz * pz
        if th2 < 1e-16:
            c1, c2 = 1.0, 0.5
        else:
            thn = np.sqrt(th2)
            c1, c2 = np.sin(thn) / thn, (1.0 - np.cos(thn)) / th2
        qx_, qy_, qz_ = py * bz - pz * by, pz * bx - px * bz, px * by - py * bx  # φ × b
        rx, ry, rz = py * qz_ - pz * qy_, pz * qx_ - px * qz_, px * qy_ - py * qx_  # φ × (φ × b)
        ab[0] = bx - c1 * qx_ + c2 * rx
        ab[1] = by - c1 * qy_ + c2 * ry
        ab[2] = bz - c1 * qz_ + c2 * rz
        for a in range(3):
            f[a] = m_disp * ab[a]  # Froude–Krylov force at CB, body FRD [N]
        for a in range(6):
            acc = wrench_ext[i, a]
            for b in range(3):
                acc += M_a[a, b] * ab[b]
            wrench_out[i, a] = acc
        wrench_out[i, 0] += f[0]
        wrench_out[i, 1] += f[1]
        wrench_out[i, 2] += f[2]
        wrench_out[i, 3] += r_b[1] * f[2] - r_b[2] * f[1]
        wrench_out[i, 4] += r_b[2] * f[0] - r_b[0] * f[2]
        wrench_out[i, 5] += r_b[0] * f[1] - r_b[1] * f[0]


@numba.njit(cache=True, error_model="numpy")
def wave_step(qpos, qvel, t_mid, half_dt, ws, current_ned):
    """wave_step_kernel with its fixed arguments by name (ws: WaveStep) and the current NED [N, 3] m/s."""
    wave_step_kernel(
        qpos, qvel, t_mid, half_dt, ws.amp, ws.omega, ws.k, ws.dir_ne, ws.phase, ws.M_a, ws.m_disp, ws.r_b,
        current_ned, ws.wrench_ext, ws.water_out, ws.wrench_out,
    )  # fmt: skip


jitcache.depends_on(wave_step_kernel, mj_body_rotation)  # numba's cache would not see an edit of frames_jit
jitcache.depends_on(wave_step, wave_step_kernel)
