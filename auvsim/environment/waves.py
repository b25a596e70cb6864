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

The compiled per-step update (wave_step_kernel) does not evaluate an exponential,
a sine and a cosine per component at every step: it keeps each vehicle's cos θ_j,
sin θ_j and e^{−k_j z} (WaveTracks) and turns them on by the step's small Δθ_j and
Δz with polynomials, evaluating the closed form exactly once a simulated second.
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
        self.tracks = start_tracks(self)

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


#: the wave kernel's state along each vehicle's track (start_tracks): per component j, the constants
#: k_j·cos β_j, k_j·sin β_j [1/m] and a_j ω_j [m/s], per vehicle the largest k_j [1/m] and ω_j [rad/s];
#: then cos θ_j, sin θ_j and the depth decay e^{−k_j z} at the last evaluation [N, M], that evaluation's
#: mid-step north, east [m], depth z ≥ 0 [m] and time [s] as last [N, 4], and the time [s] of the last
#: exact evaluation anchor_t [N] (NaN: none yet)
WaveTracks = namedtuple("WaveTracks", "k_north k_east amp_omega k_max omega_max cos_th sin_th decay last anchor_t")

#: an exact evaluation (an exponential, a sine and a cosine per component) at least this often [s]; in
#: between, each step turns the last cos θ_j, sin θ_j by the step's Δθ_j and scales the decay by
#: e^{−k_j Δz}, with polynomials (wave_step_kernel)
ANCHOR_S = 1.0
#: the largest |Δθ_j| and |k_j Δz| [rad] the polynomials take (their truncation error below 3e-17 there);
#: a longer step (a jump, a fast or short wave) is evaluated exactly
STEP_MAX = 0.1


def start_tracks(field) -> WaveTracks:
    """A WaveField's kernel state before its first evaluation."""
    n, m = field.amp_m.shape
    return WaveTracks(
        np.ascontiguousarray(field.k * field.dir_ne[..., 0]),
        np.ascontiguousarray(field.k * field.dir_ne[..., 1]),
        field.amp_m * field.omega,
        field.k.max(axis=1),
        np.where(field.amp_m > 0, field.omega, 0.0).max(axis=1),
        np.zeros((n, m)),
        np.zeros((n, m)),
        np.zeros((n, m)),
        np.full((n, 4), np.nan),
        np.full(n, np.nan),
    )


#: wave_step_kernel's arguments that stay the same for a World's life, by name (the compiled stepper
#: takes them so): whether waves are on; the WaveField's components (amp_m, omega, k, dir_ne, phase) and
#: its kernel state (WaveTracks); the vehicle's added mass M_a [6, 6], displaced mass m_disp [kg] and
#: centre of buoyancy r_b [3] m; the user's extra wrench FRD [N, 6]; the outputs water velocity NED [N, 3]
#: and wrench [N, 6]
WaveStep = namedtuple(
    "WaveStep", "active amp omega k dir_ne phase tracks M_a m_disp r_b wrench_ext water_out wrench_out"
)

# Taylor coefficients of sin d (odd powers to d⁹), cos d (to d¹⁰) and eʸ (to y⁹); at |d|, |y| ≤ STEP_MAX
# the first term left out is below 3e-17
_S3, _S5, _S7, _S9 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
_C2, _C4, _C6, _C8, _C10 = -0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0, -1.0 / 3628800.0
_E2, _E3, _E4, _E5, _E6, _E7, _E8, _E9 = (1.0 / np.prod(np.arange(1.0, i + 1)) for i in range(2, 10))


@numba.njit(cache=True, error_model="numpy", inline="always")
def _evaluate_exactly(tr, i, p0, p1, depth, t_mid, amp, omega, k, dir_ne, phase):
    """cos θ_j, sin θ_j and e^{−k_j z} of vehicle i from the closed form (WaveField.kinematics's terms)."""
    for j in range(amp.shape[1]):
        th = k[i, j] * (dir_ne[i, j, 0] * p0 + dir_ne[i, j, 1] * p1) - omega[i, j] * t_mid + phase[i, j]
        tr.cos_th[i, j] = np.cos(th)
        tr.sin_th[i, j] = np.sin(th)
        tr.decay[i, j] = np.exp(-k[i, j] * depth)
    tr.anchor_t[i] = t_mid


@numba.njit(cache=True, error_model="numpy", inline="always")
def _turn_phases(tr, i, omega, k, dn, de, dz, dt):
    """Vehicle i's cos θ_j, sin θ_j and e^{−k_j z} moved on by a step of dn, de [m] north and east, dz [m]
    in depth and dt [s]: θ_j grows by Δ = k_j (cos β_j dn + sin β_j de) − ω_j dt, so (cos, sin) turn by
    Δ and the decay scales by e^{−k_j dz} (exact identities; the polynomials are exact to 3e-17 for
    |Δ|, k_j |dz| ≤ STEP_MAX). No reductions, so the compiler can vectorise it across the components."""
    kn, ke, c, s, e = tr.k_north[i], tr.k_east[i], tr.cos_th[i], tr.sin_th[i], tr.decay[i]
    w, kk = omega[i], k[i]
    for j in range(c.shape[0]):
        d = kn[j] * dn + ke[j] * de - w[j] * dt
        d2 = d * d
        sd = d * (1.0 + d2 * (_S3 + d2 * (_S5 + d2 * (_S7 + d2 * _S9))))
        cd = 1.0 + d2 * (_C2 + d2 * (_C4 + d2 * (_C6 + d2 * (_C8 + d2 * _C10))))
        c0, s0 = c[j], s[j]
        c[j] = c0 * cd - s0 * sd
        s[j] = s0 * cd + c0 * sd
        y = -kk[j] * dz
        ey = 1.0 + y * (
            1.0 + y * (_E2 + y * (_E3 + y * (_E4 + y * (_E5 + y * (_E6 + y * (_E7 + y * (_E8 + y * _E9)))))))
        )
        e[j] = e[j] * ey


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
    tr,
    M_a,
    m_disp,
    r_b,
    current_ned,
    wrench_ext,
    water_out,
    wrench_out,
):
    """Compiled per-step wave update of World (WaveField.kinematics and wave_wrench to within rounding:
    1e-13 of their scale along long tracks, tests/environment/test_waves.py). From MuJoCo's free-joint
    qpos/qvel of N vehicles at the step start (world NWU, body FLU), write the mid-step water velocity
    NED [N,3] (m/s) into water_out and the external wrench FRD at CO [N,6] (N, N m) into wrench_out.
    The phases of each vehicle's components come from its WaveTracks state (tr): turned on from the
    last evaluation (_turn_phases), or evaluated exactly every ANCHOR_S of time, at the first call and
    after a long step."""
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
        last = tr.last[i]
        dn, de, dz, dt = p[0] - last[0], p[1] - last[1], depth - last[2], t_mid - last[3]
        turn = tr.k_max[i] * (abs(dn) + abs(de)) + tr.omega_max[i] * abs(dt)  # ≥ every |Δθ_j|; NaN at first
        if abs(t_mid - tr.anchor_t[i]) < ANCHOR_S and turn <= STEP_MAX and tr.k_max[i] * abs(dz) <= STEP_MAX:
            _turn_phases(tr, i, omega, k, dn, de, dz, dt)
        else:
            _evaluate_exactly(tr, i, p[0], p[1], depth, t_mid, amp, omega, k, dir_ne, phase)
        last[0], last[1], last[2], last[3] = p[0], p[1], depth, t_mid
        vx = vy = vz = ax = ay = az = 0.0
        for j in range(m):
            aw = tr.amp_omega[i, j] * tr.decay[i, j]  # velocity amplitude a_j ω_j e^{−k_j z} [m/s]
            c, s = tr.cos_th[i, j], tr.sin_th[i, j]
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
        qpos, qvel, t_mid, half_dt, ws.amp, ws.omega, ws.k, ws.dir_ne, ws.phase, ws.tracks, ws.M_a, ws.m_disp,
        ws.r_b, current_ned, ws.wrench_ext, ws.water_out, ws.wrench_out,
    )  # fmt: skip


jitcache.depends_on(wave_step_kernel, mj_body_rotation)  # numba's cache would not see an edit of frames_jit
jitcache.depends_on(wave_step, wave_step_kernel)
