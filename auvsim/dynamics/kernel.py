"""Compiled (numba) fast path of hydrodynamics.HydroModel for the MuJoCo world.

Same equations as hydrodynamics.py, written as one loop over vehicles so that
a whole stage of the integrator costs one call and no temporary arrays. The
numpy HydroModel stays the readable reference; tests/dynamics/test_hydrodynamics.py
(test_compiled_kernel_matches_numpy) requires both to agree on random states.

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
    ns = strip_x.shape[0]
    R = np.empty((3, 3))
    nu = np.empty(6)
    nur = np.empty(6)
    s = np.empty(6)
    crb = np.empty(6)
    rhs = np.empty(6)
    nd = np.empty(6)
    tau = np.empty(6)
    CA = np.zeros((6, 6))
    for i in range(n):
        mj_body_rotation(qpos, i, R)  # MuJoCo FLU -> NWU
        for a in range(3):
            for b in range(3):
                sgn = 1.0 if (a == 0) == (b == 0) else -1.0
                C_out[i, a, b] = R[a, b] * sgn
        vx, vy, vz = qvel[6 * i], qvel[6 * i + 1], qvel[6 * i + 2]
        # v_b (FLU) = Rᵀ v_world, then to FRD
        nu[0] = R[0, 0] * vx + R[1, 0] * vy + R[2, 0] * vz
        nu[1] = -(R[0, 1] * vx + R[1, 1] * vy + R[2, 1] * vz)
        nu[2] = -(R[0, 2] * vx + R[1, 2] * vy + R[2, 2] * vz)
        nu[3] = qvel[6 * i + 3]
        nu[4] = -qvel[6 * i + 4]
        nu[5] = -qvel[6 * i + 5]
        C = C_out[i]
        for a in range(3):
            vcb = C[0, a] * vc_ned[i, 0] + C[1, a] * vc_ned[i, 1] + C[2, a] * vc_ned[i, 2]
            vcb_out[i, a] = vcb
            vb_out[i, a] = nu[a]
            wb_out[i, a] = nu[3 + a]
            nur[a] = nu[a] - vcb
            nur[3 + a] = nu[3 + a]
        # rigid-body Coriolis C_RB(ν)ν = [ω × s1; v × s1 + ω × s2], s = M_RB ν
        for a in range(6):
            acc = 0.0
            for b in range(6):
                acc += M_rb[a, b] * nu[b]
            s[a] = acc
        p, q, r = nu[3], nu[4], nu[5]
        u, v, w = nu[0], nu[1], nu[2]
        crb[0] = q * s[2] - r * s[1]
        crb[1] = r * s[0] - p * s[2]
        crb[2] = p * s[1] - q * s[0]
        crb[3] = v * s[2] - w * s[1] + q * s[5] - r * s[4]
        crb[4] = w * s[0] - u * s[2] + r * s[3] - p * s[5]
        crb[5] = u * s[1] - v * s[0] + p * s[4] - q * s[3]
        # added-mass Coriolis as a masked matrix (Munk switch)
        for a in range(6):
            acc = 0.0
            for b in range(6):
                acc += M_a[a, b] * nur[b]
            s[a] = acc
        # C_A = [[0, -S(s1)], [-S(s1), -S(s2)]]
        for blk in range(2):
            ro = 3 * blk
            co = 3 - ro
            CA[ro + 0, co + 1] = s[2]
            CA[ro + 0, co + 2] = -s[1]
            CA[ro + 1, co + 0] = -s[2]
            CA[ro + 1, co + 2] = s[0]
            CA[ro + 2, co + 0] = s[1]
            CA[ro + 2, co + 1] = -s[0]
        CA[3, 4] = s[5]
        CA[3, 5] = -s[4]
        CA[4, 3] = -s[5]
        CA[4, 5] = s[3]
        CA[5, 3] = s[4]
        CA[5, 4] = -s[3]
        ur, vr, wr = nur[0], nur[1], nur[2]
        U2 = ur * ur + vr * vr + wr * wr
        Ur = np.sqrt(U2)
        fade = np.exp(-P[P_DECAY] * Ur)
        for a in range(6):
            acc = 0.0
            for b in range(6):
                acc += munk[a, b] * CA[a, b] * nur[b]
            dl = d_lin[a] * fade if a < 2 else d_lin[a]
            rhs[a] = -crb[a] - acc - dl * nur[a] - d_quad[a] * abs(nur[a]) * nur[a]
        # restoring: f_g = W e, f_b = -B e with e = C_nbᵀ [0,0,1] (third row of C)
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
        # cross-flow strips
        Yc = 0.0
        Zc = 0.0
        Mc = 0.0
        Nc = 0.0
        qr, rr = nur[4], nur[5]
        for k in range(ns):
            x = strip_x[k]
            vh = vr + x * rr
            vv = wr - x * qr
            uh = abs(vh) * vh
            uv = abs(vv) * vv
            Yc += uh
            Zc += uv
            Mc += uv * x
            Nc += uh * x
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
            acc = 0.0
            for b in range(6):
                acc += M_inv[a, b] * rhs[b]
            nd[a] = acc
            nu_dot_out[i, a] = acc
        # τ_rb = M_RB ν̇ + C_RB ν, FRD -> MuJoCo: force to world NWU, torque to body FLU
        for a in range(6):
            acc = crb[a]
            for b in range(6):
                acc += M_rb[a, b] * nd[b]
            tau[a] = acc
        fx, fy, fz = tau[0], -tau[1], -tau[2]
        qfrc[6 * i] += R[0, 0] * fx + R[0, 1] * fy + R[0, 2] * fz
        qfrc[6 * i + 1] += R[1, 0] * fx + R[1, 1] * fy + R[1, 2] * fz
        qfrc[6 * i + 2] += R[2, 0] * fx + R[2, 1] * fy + R[2, 2] * fz
        qfrc[6 * i + 3] += tau[3]
        qfrc[6 * i + 4] += -tau[4]
        qfrc[6 * i + 5] += -tau[5]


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
