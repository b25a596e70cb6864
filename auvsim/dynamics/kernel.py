"""Compiled (numba) fast path of hydrodynamics.HydroModel for the MuJoCo world.

Same equations as hydrodynamics.py, for all vehicles in one call per stage of
the integrator. The matrix products and the cross-flow strip sums run with the
loop over vehicles innermost, which the compiler vectorises (one vehicle per
lane, each vehicle's sums in the same order, so the same bits as one vehicle at
a time); the trigonometry and the rest run one vehicle at a time. The numpy
HydroModel stays the readable reference; tests/dynamics/test_hydrodynamics.py
requires both to agree on random states (test_compiled_kernel_matches_numpy)
and the kernel's bits not to depend on how many vehicles it is given.

Inputs are MuJoCo's raw arrays (world NWU, body FLU); outputs are FRD/NED.
"""

from __future__ import annotations

import numba
import numpy as np

from auvsim import jitcache
from auvsim.dynamics.hydrodynamics import MUNK_ENTRIES, HydroModel
from auvsim.frames_jit import mj_body_rotation

# indices into the flat parameter vector
(
    P_W,
    P_B,
    P_RGX,
    P_RGY,
    P_RGZ,
    P_RBX,
    P_RBY,
    P_RBZ,
    P_DECAY,
    P_RHO,
    P_S,
    P_CD0,
    P_CLA,
    P_KIND,
    P_CF,
    P_KR,
    P_KS,
    P_XR,
    P_XS,
    P_DP,
    P_KT0,
    P_KTM,
    P_KQ0,
    P_KQM,
    P_JMAX,
    P_KTC,
    P_KQC,
    P_TPROP,
    P_WAKE,
    P_ROLL,
    P_CLB,
    P_KRD,
    P_KSD,
    P_COUNT,
) = range(34)


# rows of forcing's per-vehicle scratch pv [row, vehicle], body FRD, SI: ν and ν_r = ν − [v_c,b, 0]
# [m/s, rad/s], M_RB ν and M_A ν_r [kg m/s, kg m²/s], C_RB ν (then τ_rb) [N, N m], the four cross-flow
# sums [m²/s², m³/s²], rhs [N, N m], ν̇ [m/s², rad/s²], C_A(ν_r) ν_r [N, N m]
PV_NU, PV_NUR, PV_SRB, PV_SA, PV_CRB, PV_STRIP, PV_RHS, PV_ND, PV_CA = 0, 6, 12, 18, 24, 30, 34, 40, 46
PV_ROWS = 52
# C_A(ν_r) = [[0, −S(s1)], [−S(s1), −S(s2)]], s = M_A ν_r: entry [a, b] is CA_SIGN[a, b] s[CA_FROM[a, b]],
# or 0 where CA_FROM is −1
CA_FROM = np.full((6, 6), -1, np.int64)
CA_SIGN = np.zeros((6, 6))
for _a, _b, _k, _sign in (
    (0, 4, 2, 1), (0, 5, 1, -1), (1, 3, 2, -1), (1, 5, 0, 1), (2, 3, 1, 1), (2, 4, 0, -1),
    (3, 1, 2, 1), (3, 2, 1, -1), (4, 0, 2, -1), (4, 2, 0, 1), (5, 0, 1, 1), (5, 1, 0, -1),
    (3, 4, 5, 1), (3, 5, 4, -1), (4, 3, 5, -1), (4, 5, 3, 1), (5, 3, 4, 1), (5, 4, 3, -1),
):  # fmt: skip
    CA_FROM[_a, _b], CA_SIGN[_a, _b] = _k, _sign
#: from this many vehicles on, forcing's loops over vehicles are the inner ones (vectorised)
VECTOR_MIN = 8


def kernel_params(hm: HydroModel):
    """Pack a HydroModel into the arrays the kernel takes."""
    P = np.zeros(P_COUNT)
    P[P_W], P[P_B] = hm.W, hm.B
    P[P_RGX : P_RGZ + 1] = hm.r_g
    P[P_RBX : P_RBZ + 1] = hm.r_b
    P[P_DECAY], P[P_RHO], P[P_S], P[P_CD0] = hm.d_decay, hm.rho, hm.S, hm.CD0
    P[P_CLA], P[P_KIND], P[P_CF] = hm.CL_alpha, hm.k_induced, hm.cf_gain
    P[P_KR], P[P_KS], P[P_XR], P[P_XS] = hm.k_rudder, hm.k_stern, hm.x_r, hm.x_s
    P[P_DP], P[P_KT0], P[P_KTM], P[P_KQ0], P[P_KQM] = hm.D_prop, hm.KT0, hm.KTm, hm.KQ0, hm.KQm
    P[P_JMAX], P[P_KTC], P[P_KQC] = hm.Jmax, hm.kT, hm.kQ
    P[P_TPROP], P[P_WAKE], P[P_ROLL] = hm.t_prop, hm.wake, hm.roll_frac
    P[P_CLB] = hm.CL_beta
    P[P_KRD], P[P_KSD] = hm.k_rudder_drag, hm.k_stern_drag
    munk_mask = np.ones((6, 6))
    if not hm.h["hydro_munk_moments"]:
        for i, j in MUNK_ENTRIES:
            munk_mask[i, j] = 0.0
    return (
        P,
        hm.strip_x.copy(),
        hm.d_lin.copy(),
        np.asarray(hm.d_quad, float).copy(),
        np.ascontiguousarray(hm.M_rb),
        np.ascontiguousarray(hm.M_a),
        np.ascontiguousarray(np.linalg.inv(hm.M)),
        munk_mask,
    )


# error_model numpy: no check of each divisor for zero (a zero gives inf or NaN, which the
# divergence check reports), the same bits otherwise; about 3 % off a step (docs/benchmarks.md)
@numba.njit(cache=True, fastmath=False, error_model="numpy")
def forcing(
    qpos,
    qvel,
    act,
    vc_ned,
    tau_ext,
    P,
    strip_x,
    d_lin,
    d_quad,
    M_rb,
    M_a,
    M_inv,
    munk,
    qfrc,
    nu_dot_out,
    C_out,
    vb_out,
    wb_out,
    vcb_out,
):
    """For N vehicles (tau_ext [N,6]: extra wrench FRD at CO): add the wrench τ_rb to qfrc (MuJoCo free-joint coordinates) and
    write ν̇ [N,6] FRD, C_nb [N,3,3], v_b, w_b, v_c_b [N,3] FRD into the *_out arrays."""
    n = vc_ned.shape[0]
    R = np.empty((3, 3))
    nur = np.empty(6)
    rhs = np.empty(6)
    pv = np.empty((PV_ROWS, n))  # per-vehicle quantities as rows [row, vehicle] (see the module doc)
    # kinematics: C_nb, ν and ν_r = ν − [v_c,b, 0] (FRD)
    for i in range(n):
        mj_body_rotation(qpos, i, R)  # MuJoCo FLU -> NWU
        for a in range(3):
            for b in range(3):
                sgn = 1.0 if (a == 0) == (b == 0) else -1.0
                C_out[i, a, b] = R[a, b] * sgn
        vx, vy, vz = qvel[6 * i], qvel[6 * i + 1], qvel[6 * i + 2]
        # v_b (FLU) = Rᵀ v_world, then to FRD
        pv[PV_NU + 0, i] = R[0, 0] * vx + R[1, 0] * vy + R[2, 0] * vz
        pv[PV_NU + 1, i] = -(R[0, 1] * vx + R[1, 1] * vy + R[2, 1] * vz)
        pv[PV_NU + 2, i] = -(R[0, 2] * vx + R[1, 2] * vy + R[2, 2] * vz)
        pv[PV_NU + 3, i] = qvel[6 * i + 3]
        pv[PV_NU + 4, i] = -qvel[6 * i + 4]
        pv[PV_NU + 5, i] = -qvel[6 * i + 5]
        C = C_out[i]
        for a in range(3):
            vcb = C[0, a] * vc_ned[i, 0] + C[1, a] * vc_ned[i, 1] + C[2, a] * vc_ned[i, 2]
            vcb_out[i, a] = vcb
            vb_out[i, a] = pv[PV_NU + a, i]
            wb_out[i, a] = pv[PV_NU + 3 + a, i]
            pv[PV_NUR + a, i] = pv[PV_NU + a, i] - vcb
            pv[PV_NUR + 3 + a, i] = pv[PV_NU + 3 + a, i]
    # M_RB ν and M_A ν_r
    _matvec(M_rb, pv, PV_NU, PV_SRB, n, False)
    _matvec(M_a, pv, PV_NUR, PV_SA, n, False)
    # rigid-body Coriolis C_RB(ν)ν = [ω × s1; v × s1 + ω × s2], s = M_RB ν
    for i in range(n):
        u, v, w = pv[PV_NU, i], pv[PV_NU + 1, i], pv[PV_NU + 2, i]
        p, q, r = pv[PV_NU + 3, i], pv[PV_NU + 4, i], pv[PV_NU + 5, i]
        s0, s1, s2 = pv[PV_SRB, i], pv[PV_SRB + 1, i], pv[PV_SRB + 2, i]
        s3, s4, s5 = pv[PV_SRB + 3, i], pv[PV_SRB + 4, i], pv[PV_SRB + 5, i]
        pv[PV_CRB + 0, i] = q * s2 - r * s1
        pv[PV_CRB + 1, i] = r * s0 - p * s2
        pv[PV_CRB + 2, i] = p * s1 - q * s0
        pv[PV_CRB + 3, i] = v * s2 - w * s1 + q * s5 - r * s4
        pv[PV_CRB + 4, i] = w * s0 - u * s2 + r * s3 - p * s5
        pv[PV_CRB + 5, i] = u * s1 - v * s0 + p * s4 - q * s3
    _crossflow(strip_x, pv, n)  # the cross-flow strips' sums
    _added_mass_coriolis(munk, pv, n)  # C_A(ν_r) ν_r, masked (Munk switch)
    # the generalised forces rhs = τ − C_RB ν − C_A ν_r − D ν_r − g + M_A ν̇_c, one vehicle at a time
    for i in range(n):
        for a in range(6):
            nur[a] = pv[PV_NUR + a, i]
        p, q, r = pv[PV_NU + 3, i], pv[PV_NU + 4, i], pv[PV_NU + 5, i]
        ur, vr, wr = nur[0], nur[1], nur[2]
        U2 = ur * ur + vr * vr + wr * wr
        Ur = np.sqrt(U2)
        fade = np.exp(-P[P_DECAY] * Ur)
        for a in range(6):
            dl = d_lin[a] * fade if a < 2 else d_lin[a]
            rhs[a] = -pv[PV_CRB + a, i] - pv[PV_CA + a, i] - dl * nur[a] - d_quad[a] * abs(nur[a]) * nur[a]
        # restoring: f_g = W e, f_b = -B e with e = C_nbᵀ [0,0,1] (third row of C)
        C = C_out[i]
        ex, ey, ez = C[2, 0], C[2, 1], C[2, 2]
        fgx, fgy, fgz = P[P_W] * ex, P[P_W] * ey, P[P_W] * ez
        fbx, fby, fbz = -P[P_B] * ex, -P[P_B] * ey, -P[P_B] * ez
        gx, gy, gz = P[P_RGX], P[P_RGY], P[P_RGZ]
        bx, by, bz = P[P_RBX], P[P_RBY], P[P_RBZ]
        rhs[0] += fgx + fbx
        rhs[1] += fgy + fby
        rhs[2] += fgz + fbz
        rhs[3] += gy * fgz - gz * fgy + by * fbz - bz * fby
        rhs[4] += gz * fgx - gx * fgz + bz * fbx - bx * fbz
        rhs[5] += gx * fgy - gy * fgx + bx * fby - by * fbx
        # propeller
        d_r, d_s, rpm = act[3 * i], act[3 * i + 1], act[3 * i + 2]
        nr = rpm / 60.0
        na = abs(nr) * nr
        X_p = P[P_KTC] * P[P_KT0] * na
        Q_p = P[P_KQC] * P[P_KQ0] * na
        if nr > 0:
            ja = (P[P_WAKE] * Ur / P[P_DP]) * abs(nr)
            X_p += P[P_KTC] * (P[P_KTM] - P[P_KT0]) / P[P_JMAX] * ja
            Q_p += P[P_KQC] * (P[P_KQM] - P[P_KQ0]) / P[P_JMAX] * ja
        # fins
        Y_r = -P[P_KR] * (ur * ur + vr * vr) * d_r
        Z_s = -P[P_KS] * (ur * ur + wr * wr) * d_s
        # hull lift and drag
        alpha = np.arctan2(wr, ur)
        CL = P[P_CLA] * alpha
        CD = P[P_CD0] + P[P_KIND] * CL * CL
        qS = 0.5 * P[P_RHO] * U2 * P[P_S]
        ca, sa = np.cos(alpha), np.sin(alpha)
        # hull lift from sideslip (horizontal plane)
        beta = np.arctan2(vr, ur)
        CLb = P[P_CLB] * beta
        F_side = qS * CLb
        F_side_drag = qS * P[P_KIND] * CLb * CLb
        cb, sb = np.cos(beta), np.sin(beta)
        Yc, Zc, Mc, Nc = pv[PV_STRIP, i], pv[PV_STRIP + 1, i], pv[PV_STRIP + 2, i], pv[PV_STRIP + 3, i]
        cf = P[P_CF]
        rhs[0] += (
            (1 - P[P_TPROP]) * X_p
            + Y_r * d_r
            + Z_s * d_s
            - P[P_KRD] * (ur * ur + vr * vr) * d_r * d_r
            - P[P_KSD] * (ur * ur + wr * wr) * d_s * d_s
            - ca * qS * CD
            + sa * qS * CL
            + sb * F_side
            - cb * F_side_drag
        )
        rhs[1] += Y_r - cb * F_side - sb * F_side_drag - cf * Yc
        rhs[2] += Z_s - sa * qS * CD - ca * qS * CL - cf * Zc
        rhs[3] += P[P_ROLL] * Q_p
        rhs[4] += -P[P_XS] * Z_s + cf * Mc
        rhs[5] += P[P_XR] * Y_r - cf * Nc
        for a in range(6):
            rhs[a] += tau_ext[i, a]
        # M_A ν̇_c with ν̇_c = [−ω × v_c,b, 0]
        cx, cy, cz = vcb_out[i, 0], vcb_out[i, 1], vcb_out[i, 2]
        ncx = -(q * cz - r * cy)
        ncy = -(r * cx - p * cz)
        ncz = -(p * cy - q * cx)
        for a in range(6):
            rhs[a] += M_a[a, 0] * ncx + M_a[a, 1] * ncy + M_a[a, 2] * ncz
        for a in range(6):
            pv[PV_RHS + a, i] = rhs[a]
    # ν̇ = M⁻¹ rhs; τ_rb = M_RB ν̇ + C_RB ν
    _matvec(M_inv, pv, PV_RHS, PV_ND, n, False)
    _matvec(M_rb, pv, PV_ND, PV_CRB, n, True)
    # FRD -> MuJoCo: force to world NWU, torque to body FLU
    for i in range(n):
        C = C_out[i]
        for a in range(3):
            for b in range(3):
                sgn = 1.0 if (a == 0) == (b == 0) else -1.0
                R[a, b] = C[a, b] * sgn
        for a in range(6):
            nu_dot_out[i, a] = pv[PV_ND + a, i]
        fx, fy, fz = pv[PV_CRB, i], -pv[PV_CRB + 1, i], -pv[PV_CRB + 2, i]
        qfrc[6 * i] += R[0, 0] * fx + R[0, 1] * fy + R[0, 2] * fz
        qfrc[6 * i + 1] += R[1, 0] * fx + R[1, 1] * fy + R[1, 2] * fz
        qfrc[6 * i + 2] += R[2, 0] * fx + R[2, 1] * fy + R[2, 2] * fz
        qfrc[6 * i + 3] += pv[PV_CRB + 3, i]
        qfrc[6 * i + 4] += -pv[PV_CRB + 4, i]
        qfrc[6 * i + 5] += -pv[PV_CRB + 5, i]


@numba.njit(cache=True, inline="always")
def _matvec(M, pv, src, dst, n, add):
    """Rows dst..dst+5 of pv = M [6,6] @ rows src..src+5 (add: += instead of =), each vehicle's sum in
    the order of M's columns; vehicles in the inner loop from VECTOR_MIN on (the same bits either way)."""
    if n >= VECTOR_MIN:
        for a in range(6):
            if not add:
                for i in range(n):
                    pv[dst + a, i] = 0.0
            for b in range(6):
                m = M[a, b]
                for i in range(n):
                    pv[dst + a, i] += m * pv[src + b, i]
    else:
        for i in range(n):
            for a in range(6):
                acc = pv[dst + a, i] if add else 0.0
                for b in range(6):
                    acc += M[a, b] * pv[src + b, i]
                pv[dst + a, i] = acc


@numba.njit(cache=True, inline="always")
def _added_mass_coriolis(munk, pv, n):
    """Rows PV_CA..+5 of pv: each vehicle's Σ_b munk[a, b] C_A[a, b] ν_r[b] in the order of b, C_A =
    [[0, −S(s1)], [−S(s1), −S(s2)]] from s = M_A ν_r (rows PV_SA), its zeros included (they keep the
    signs of zeros and NaNs as a full product does); vehicles in the inner loop from VECTOR_MIN on."""
    if n >= VECTOR_MIN:
        for a in range(6):
            for i in range(n):
                pv[PV_CA + a, i] = 0.0
            for b in range(6):
                mk, k, sign = munk[a, b], CA_FROM[a, b], CA_SIGN[a, b]
                if k < 0:
                    for i in range(n):
                        pv[PV_CA + a, i] += mk * 0.0 * pv[PV_NUR + b, i]
                elif sign > 0:
                    for i in range(n):
                        pv[PV_CA + a, i] += mk * pv[PV_SA + k, i] * pv[PV_NUR + b, i]
                else:
                    for i in range(n):
                        pv[PV_CA + a, i] += mk * -pv[PV_SA + k, i] * pv[PV_NUR + b, i]
    else:
        for i in range(n):
            for a in range(6):
                acc = 0.0
                for b in range(6):
                    k = CA_FROM[a, b]
                    c = 0.0 if k < 0 else (pv[PV_SA + k, i] if CA_SIGN[a, b] > 0 else -pv[PV_SA + k, i])
                    acc += munk[a, b] * c * pv[PV_NUR + b, i]
                pv[PV_CA + a, i] = acc


@numba.njit(cache=True, inline="always")
def _crossflow(strip_x, pv, n):
    """Rows PV_STRIP..+3 of pv: each vehicle's Σ over the strips (in their order) of |v_h| v_h, |v_v| v_v,
    x |v_v| v_v and x |v_h| v_h, v_h = v_r + x r_r and v_v = w_r − x q_r [m/s] (ν_r from rows PV_NUR,
    body FRD; x [m] the strip's station along the hull, forward positive)."""
    for a in range(4):
        for i in range(n):
            pv[PV_STRIP + a, i] = 0.0
    if n >= VECTOR_MIN:
        for k in range(strip_x.shape[0]):
            x = strip_x[k]
            for i in range(n):
                vh = pv[PV_NUR + 1, i] + x * pv[PV_NUR + 5, i]
                vv = pv[PV_NUR + 2, i] - x * pv[PV_NUR + 4, i]
                uh = abs(vh) * vh
                uv = abs(vv) * vv
                pv[PV_STRIP + 0, i] += uh
                pv[PV_STRIP + 1, i] += uv
                pv[PV_STRIP + 2, i] += uv * x
                pv[PV_STRIP + 3, i] += uh * x
    else:
        for i in range(n):
            vr, wr, qr, rr = pv[PV_NUR + 1, i], pv[PV_NUR + 2, i], pv[PV_NUR + 4, i], pv[PV_NUR + 5, i]
            Yc = Zc = Mc = Nc = 0.0
            for k in range(strip_x.shape[0]):
                x = strip_x[k]
                vh = vr + x * rr
                vv = wr - x * qr
                uh = abs(vh) * vh
                uv = abs(vv) * vv
                Yc += uh
                Zc += uv
                Mc += uv * x
                Nc += uh * x
            pv[PV_STRIP, i], pv[PV_STRIP + 1, i], pv[PV_STRIP + 2, i], pv[PV_STRIP + 3, i] = Yc, Zc, Mc, Nc


@numba.njit(cache=True)
def slew_fins(ctrl, target, max_step):
    """Move each vehicle's fin inputs (ctrl [3N]: rudder, stern planes, propeller per vehicle) towards
    target [N, 2] by at most max_step [rad] (the fin servo's slew-rate limit over one step)."""
    for i in range(target.shape[0]):
        for j in range(2):
            d = target[i, j] - ctrl[3 * i + j]
            if d < -max_step:
                d = -max_step
            elif d > max_step:
                d = max_step
            ctrl[3 * i + j] += d


@numba.njit(cache=True)
def first_bad_vehicle(qpos, qvel, max_speed2, max_rate2):
    """Index of the first vehicle whose state is non-finite or beyond the speed/rate
    limits (squared, MuJoCo free-joint coordinates), or -1 when all are sane."""
    n = qvel.shape[0] // 6
    for i in range(n):
        s2 = qvel[6 * i] ** 2 + qvel[6 * i + 1] ** 2 + qvel[6 * i + 2] ** 2
        r2 = qvel[6 * i + 3] ** 2 + qvel[6 * i + 4] ** 2 + qvel[6 * i + 5] ** 2
        ok = s2 <= max_speed2 and r2 <= max_rate2  # False for NaN
        for j in range(7):
            x = qpos[7 * i + j]
            if not (x == x) or x == np.inf or x == -np.inf:
                ok = False
        if not ok:
            return i
    return -1


jitcache.depends_on(forcing, mj_body_rotation)  # numba's cache would not see an edit of frames_jit
