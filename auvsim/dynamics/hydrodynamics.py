"""Fossen 6-DOF equations of motion, batched over N vehicles with numpy.

Everything here is in the body frame FRD at the vehicle's origin CO, SI units.
For N vehicles of one type, with ν = [v_b, ω_b] the ground velocity and
ν_r = ν − [v_c,b, 0] the water-relative velocity,

    M_RB ν̇ + C_RB(ν) ν + M_A ν̇_r + C_A(ν_r) ν_r + D(ν_r) ν_r + g(η) = τ,

with the current constant in NED over a step, so d/dt(v_c,b) = −ω × v_c,b.
Added mass enters the solve exactly: ν̇ = (M_RB + M_A)⁻¹ (…), no lagged
acceleration anywhere. The rigid-body Coriolis term uses the ground velocity,
as Newton–Euler requires (Fossen's remus100.py uses ν_r there; the two agree
without current).

`HydroModel.accelerations` returns ν̇ and the wrench that, applied to a rigid
body of mass matrix M_RB, produces exactly that ν̇: τ_rb = M_RB ν̇ + C_RB(ν) ν.
The MuJoCo world applies τ_rb; the scipy reference integrates ν̇ directly.
"""

from __future__ import annotations

import numpy as np

from auvsim.frames import cross
from auvsim.vehicles.loader import Vehicle

# Structure tensor of Fossen's m2c: C(ν) = Σ_k s_k E_k with s = M ν, so that
# C = [[0, −S(s1)], [−S(s1), −S(s2)]]; E has shape (6, 6, 6) = (k, row, col).
_E = np.zeros((6, 6, 6))
for _k, (_i, _j, _sgn) in enumerate([(1, 2, 1.0), (2, 0, 1.0), (0, 1, 1.0)]):
    # −S(a)[i, j] = −a_k·ε: S(a)[1,2] = −a0, S(a)[2,0] = −a1, S(a)[0,1] = −a2
    for r0, c0 in [(0, 3), (3, 0)]:  # −S(s1) blocks
        _E[_k, r0 + _i, c0 + _j] += _sgn
        _E[_k, r0 + _j, c0 + _i] -= _sgn
    _E[3 + _k, 3 + _i, 3 + _j] += _sgn  # −S(s2) block
    _E[3 + _k, 3 + _j, 3 + _i] -= _sgn

#: zero-based entries of C_A that hold the Munk moments (Fossen 2021, Handbook of Marine Craft
#: Hydrodynamics and Motion Control, 2nd ed., the added-mass Coriolis matrix C_A of a slender body)
MUNK_ENTRIES = [(4, 0), (0, 4), (4, 2), (2, 4), (5, 0), (0, 5), (5, 1), (1, 5)]


def crossflow_points(length_m: float, strips: int, rule: str) -> tuple[np.ndarray, float]:
    """Quadrature points x_k [m] (FRD, along the hull from −L/2 to +L/2) and their common weight dx
    for the cross-flow integral, dx = L/strips.

    'midpoint': the strips' centres −L/2 + (k + ½)·dx, k = 0 … n−1: the midpoint rule of the
    integral (second order; symmetric, so pure sway gives no yaw moment).
    'fossen': n + 1 points −L/2 + k·dx, k = 0 … n, each of full weight dx, exactly as Fossen's
    crossFlowDrag (MSS / Python Vehicle Simulator gnc.py); it integrates a length of L + dx.
    """
    if strips < 2:
        raise ValueError(f"cross-flow strips must be >= 2, got {strips}")
    dx = length_m / strips
    if rule == "midpoint":
        return -length_m / 2 + dx * (np.arange(strips) + 0.5), dx
    if rule == "fossen":
        return -length_m / 2 + dx * np.arange(strips + 1), dx
    raise ValueError(f"unknown cross-flow quadrature {rule!r}: 'midpoint' or 'fossen'")


def m2c(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Fossen's skew-symmetric Coriolis matrix C(ν) [..., 6, 6] from a 6x6 mass matrix."""
    s = np.asarray(nu) @ (0.5 * (M + M.T)).T
    return np.einsum("...k,kij->...ij", s, _E)


class HydroModel:
    """Batched forcing for one vehicle type; all arrays are (N, ...) in FRD at CO, SI."""

    def __init__(self, vehicle: Vehicle):
        self.vehicle = vehicle
        h = vehicle.hydro
        self.h = h
        self.rho = h["hydro_rho"]
        self.M_rb = vehicle.M_rb
        self.M_a = vehicle.M_a
        self.M = vehicle.M
        self.M_inv_T = np.linalg.inv(self.M).T
        self.M_rb_T = self.M_rb.T
        self.M_a_T = self.M_a.T
        E_a = _E.copy()
        if not h["hydro_munk_moments"]:
            for i, j in MUNK_ENTRIES:
                E_a[:, i, j] = 0.0
        self._E_flat = _E.reshape(6, 36)
        self._E_a_flat = E_a.reshape(6, 36)
        # restoring
        self.W = vehicle.weight_n
        self.B = h["hydro_buoyancy"]
        self.r_g = vehicle.r_cg_frd_m
        self.r_b = h["hydro_r_cb"]
        # linear damping, Fossen's remus100 structure
        Ts, Tsw, Th, Ty = h["hydro_lin_damp_time_constants"]
        zr, zp = h["hydro_lin_damp_zeta"]
        Md = np.diag(self.M)
        bg = self.W * self.r_g[2] - self.B * self.r_b[2]  # W z_g − B z_b [N m]
        w_roll = np.sqrt(max(bg, 0.0) / Md[3])
        w_pitch = np.sqrt(max(bg, 0.0) / Md[4])
        self.d_lin = np.array(
            [Md[0] / Ts, Md[1] / Tsw, Md[2] / Th, 2 * zr * w_roll * Md[3], 2 * zp * w_pitch * Md[4], Md[5] / Ty]
        )
        self.d_decay = h["hydro_lin_damp_speed_decay"]
        self.d_quad = h["hydro_quad_damping"]
        # hull lift and drag (low-aspect-ratio wing, Beard & McLain)
        self.S = h["hydro_hull_ref_area"]
        self.CD0 = h["hydro_hull_cd0"]
        span = h["hydro_hull_diameter"]
        self.AR = span**2 / self.S
        self.CL_alpha = np.pi * self.AR / (1 + np.sqrt(1 + (self.AR / 2) ** 2))
        self.k_induced = 1.0 / (np.pi * h["hydro_hull_oswald"] * self.AR)
        self.CL_beta = h.get("hydro_hull_sway_lift", 0.0) * self.CL_alpha  # horizontal plane
        # cross-flow drag ∫ ½ρ D Cd (v + x r)|v + x r| dx over the hull, by equal-weight points
        # x_k, FRD [m] (crossflow_points); the same points and weight in the compiled kernel
        self.strip_x, dx = crossflow_points(
            h["hydro_hull_length"], int(round(h["hydro_crossflow_strips"])), h["hydro_crossflow_quadrature"]
        )
        self.cf_gain = 0.5 * self.rho * h["hydro_hull_diameter"] * h["hydro_crossflow_cd"] * dx
        # fins
        Ar, CLr, xr = h["hydro_rudder"]
        As, CLs, xs = h["hydro_stern_planes"]
        self.k_rudder = 0.5 * self.rho * Ar * CLr
        self.k_stern = 0.5 * self.rho * As * CLs
        # fin drag beside the lift's projection: X = −½ρU²A·cd·δ² per fin
        cd_fin = h.get("hydro_fin_drag_cd", 0.0)
        self.k_rudder_drag = 0.5 * self.rho * Ar * cd_fin
        self.k_stern_drag = 0.5 * self.rho * As * cd_fin
        self.x_r, self.x_s = xr, xs
        # propeller
        D = h["hydro_prop_diameter"]
        self.D_prop = D
        self.KT0, self.KTm = h["hydro_prop_kt"]
        self.KQ0, self.KQm = h["hydro_prop_kq"]
        self.Jmax = h["hydro_prop_jmax"]
        self.kT = self.rho * D**4
        self.kQ = self.rho * D**5
        self.t_prop = h["hydro_prop_thrust_deduction"]
        self.wake = h["hydro_prop_wake_factor"]
        self.roll_frac = h["hydro_prop_roll_torque_fraction"]

    # ------------------------------------------------------------------ forces
    def restoring(self, C_nb: np.ndarray) -> np.ndarray:
        """g(η) [N, 6]: gravity/buoyancy wrench as it enters the left-hand side."""
        e_down_b = C_nb[:, 2, :]  # NED z axis in body = C_nbᵀ e_z
        f_g = self.W * e_down_b
        f_b = -self.B * e_down_b
        g = np.empty((C_nb.shape[0], 6))
        g[:, :3] = -(f_g + f_b)
        g[:, 3:] = -(cross(self.r_g, f_g) + cross(self.r_b, f_b))
        return g

    def propeller(self, n_rpm: np.ndarray, U_r: np.ndarray):
        """Propeller thrust X [N] and shaft torque Q [N m] for speeds n [rpm], water speed U_r [m/s]."""
        n = n_rpm / 60.0
        na = np.abs(n) * n
        Ja_term = (self.wake * U_r / self.D_prop) * np.abs(n)
        fwd = n > 0
        X = self.kT * (self.KT0 * na + np.where(fwd, (self.KTm - self.KT0) / self.Jmax * Ja_term, 0.0))
        Q = self.kQ * (self.KQ0 * na + np.where(fwd, (self.KQm - self.KQ0) / self.Jmax * Ja_term, 0.0))
        return X, Q

    def external_forces(self, nu_r: np.ndarray, act: np.ndarray) -> np.ndarray:
        """τ [N, 6]: propeller, fins, hull lift/drag and cross-flow drag (water-relative ν_r)."""
        u, v, w = nu_r[:, 0], nu_r[:, 1], nu_r[:, 2]
        q, r = nu_r[:, 4], nu_r[:, 5]
        d_r, d_s, n_rpm = act[:, 0], act[:, 1], act[:, 2]
        U2 = u * u + v * v + w * w
        U_r = np.sqrt(U2)
        tau = np.zeros((nu_r.shape[0], 6))
        # propeller
        X_p, Q_p = self.propeller(n_rpm, U_r)
        # fins
        Urh2 = u * u + v * v
        Urv2 = u * u + w * w
        Y_r = -self.k_rudder * Urh2 * d_r
        Z_s = -self.k_stern * Urv2 * d_s
        X_fins = Y_r * d_r + Z_s * d_s  # lift projected on x: −½ρU²A·CL·δ²
        X_fins = X_fins - self.k_rudder_drag * Urh2 * d_r * d_r - self.k_stern_drag * Urv2 * d_s * d_s
        # hull lift and drag in X and Z
        alpha = np.arctan2(w, u)
        CL = self.CL_alpha * alpha
        CD = self.CD0 + self.k_induced * CL * CL
        qS = 0.5 * self.rho * U2 * self.S
        F_drag, F_lift = qS * CD, qS * CL
        ca, sa = np.cos(alpha), np.sin(alpha)
        # hull lift from sideslip β = atan2(v, u) and its induced drag, perpendicular to and along
        # the flow in the horizontal plane, acting at CO (no moment, like the vertical-plane lift)
        beta = np.arctan2(v, u)
        CLb = self.CL_beta * beta
        F_side, F_side_drag = qS * CLb, qS * self.k_induced * CLb * CLb
        cb, sb = np.cos(beta), np.sin(beta)
        # cross-flow drag by strips: dY at x gives dN = x dY, dZ gives dM = −x dZ
        vh = v[:, None] + self.strip_x * r[:, None]  # local sway: v + x r
        vv = w[:, None] - self.strip_x * q[:, None]  # local heave: w − x q
        Uh = np.abs(vh) * vh
        Uv = np.abs(vv) * vv
        tau[:, 0] = (1 - self.t_prop) * X_p + X_fins - ca * F_drag + sa * F_lift + sb * F_side - cb * F_side_drag
        tau[:, 1] = Y_r - cb * F_side - sb * F_side_drag - self.cf_gain * Uh.sum(1)
        tau[:, 2] = Z_s - sa * F_drag - ca * F_lift - self.cf_gain * Uv.sum(1)
        tau[:, 3] = self.roll_frac * Q_p
        tau[:, 4] = -self.x_s * Z_s + self.cf_gain * (Uv @ self.strip_x)
        tau[:, 5] = self.x_r * Y_r - self.cf_gain * (Uh @ self.strip_x)
        return tau

    def damping(self, nu_r: np.ndarray) -> np.ndarray:
        """D(ν_r) ν_r [N, 6]: linear (speed-faded in surge/sway) plus quadratic damping."""
        U_r = np.sqrt((nu_r[:, :3] ** 2).sum(1))
        fade = np.exp(-self.d_decay * U_r)
        d = np.empty_like(nu_r)
        d[:] = self.d_lin
        d[:, 0] *= fade
        d[:, 1] *= fade
        return d * nu_r + self.d_quad * np.abs(nu_r) * nu_r

    def coriolis(self, M_T: np.ndarray, E_flat: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """C(ν) ν [N, 6] for mass matrix M (given transposed) and structure tensor E."""
        s = nu @ M_T
        C = (s @ E_flat).reshape(-1, 6, 6)
        return (C @ nu[:, :, None])[:, :, 0]

    # --------------------------------------------------------------- dynamics
    def accelerations(self, C_nb, v_b, w_b, v_c_b, act, tau_ext=None):
        """Exact body accelerations.

        C_nb [N,3,3] body FRD -> NED; v_b [N,3] ground velocity, FRD [m/s];
        w_b [N,3] angular rate, FRD [rad/s]; v_c_b [N,3] current in FRD [m/s];
        act [N,3] actuator states (rudder [rad], stern planes [rad], propeller [rpm]);
        tau_ext [N,6] optional extra wrench at CO, FRD [N, N m] (disturbances, tests).
        Returns (nu_dot [N,6]: d/dt of [v_b, w_b] in FRD [m/s^2, rad/s^2],
                 tau_rb [N,6]: wrench at CO, FRD, that a rigid body M_RB needs
                 to move with nu_dot [N, N m]).
        """
        N = v_b.shape[0]
        nu = np.empty((N, 6))
        nu[:, :3] = v_b
        nu[:, 3:] = w_b
        nu_r = nu.copy()
        nu_r[:, :3] -= v_c_b
        c_rb = self.coriolis(self.M_rb_T, self._E_flat, nu)
        rhs = (
            self.external_forces(nu_r, act)
            - c_rb
            - self.coriolis(self.M_a_T, self._E_a_flat, nu_r)
            - self.damping(nu_r)
            - self.restoring(C_nb)
        )
        if tau_ext is not None:
            rhs += tau_ext
        # M_A ν̇_r = M_A ν̇ − M_A ν̇_c with ν̇_c = [−ω × v_c, 0]
        nu_c_dot = np.zeros((N, 6))
        nu_c_dot[:, :3] = -cross(w_b, v_c_b)
        rhs += nu_c_dot @ self.M_a_T
        nu_dot = rhs @ self.M_inv_T
        tau_rb = nu_dot @ self.M_rb_T + c_rb
        return nu_dot, tau_rb
