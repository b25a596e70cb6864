"""Compiled (numba) rotation helpers shared by the kernels of the hydrodynamics and the waves.

Kept apart from auvsim.frames so that code which only reads data does not import numba.
"""

import numba


@numba.njit(cache=True, inline="always")
def mj_body_rotation(qpos, i, R):
    """Write into R [3,3] the body FLU -> world NWU rotation of free-joint vehicle i (qpos as MuJoCo
    stores it, the quaternion normalised here). C_nb (FRD -> NED) is R with rows/columns 1, 2 negated
    against row/column 0 (frames.FLIP)."""
    qw, qx, qy, qz = qpos[7 * i + 3], qpos[7 * i + 4], qpos[7 * i + 5], qpos[7 * i + 6]
    inv = 1.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
    R[0, 0] = 1 - 2 * (qy * qy + qz * qz) * inv
    R[0, 1] = 2 * (qx * qy - qw * qz) * inv
    R[0, 2] = 2 * (qx * qz + qw * qy) * inv
    R[1, 0] = 2 * (qx * qy + qw * qz) * inv
    R[1, 1] = 1 - 2 * (qx * qx + qz * qz) * inv
    R[1, 2] = 2 * (qy * qz - qw * qx) * inv
    R[2, 0] = 2 * (qx * qz - qw * qy) * inv
    R[2, 1] = 2 * (qy * qz + qw * qx) * inv
    R[2, 2] = 1 - 2 * (qx * qx + qy * qy) * inv


@numba.njit(cache=True, inline="always")
def quat_to_rotmat9(w, x, y, z):
    """The nine entries (row by row) of frames.quat_to_rotmat for one quaternion (w, x, y, z), not
    normalised, in the same operations (bit-identical)."""
    return (
        1 - 2 * (y * y + z * z),
        2 * (x * y - w * z),
        2 * (x * z + w * y),
        2 * (x * y + w * z),
        1 - 2 * (x * x + z * z),
        2 * (y * z - w * x),
        2 * (x * z - w * y),
        2 * (y * z + w * x),
        1 - 2 * (x * x + y * y),
    )


@numba.njit(cache=True, inline="always")
def mj_pos_to_ned(qpos, i, out):
    """Vehicle i's position from MuJoCo's free-joint qpos (world NWU) into out [3] (NED, m), as
    frames.mj_to_ned."""
    out[0] = qpos[7 * i] * 1.0
    out[1] = qpos[7 * i + 1] * -1.0
    out[2] = qpos[7 * i + 2] * -1.0


@numba.njit(cache=True)
def mj_kinematics(qpos, qvel, pos, q, C, v_b, w_b):
    """World.kinematics for free-joint vehicles from MuJoCo's qpos [7N] / qvel [6N] (world NWU, body
    FLU): write pos_ned [N,3] m, q_nb [N,4], C_nb [N,3,3], v_b and w_b FRD [N,3] (m/s, rad/s). The
    same operations in the same order as frames.quat_to_rotmat (no normalisation), frames.apply_T and
    the FLIP sign flips, so the results are bit-identical to the numpy path."""
    for i in range(pos.shape[0]):
        w, x, y, z = qpos[7 * i + 3], qpos[7 * i + 4], qpos[7 * i + 5], qpos[7 * i + 6]
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_to_rotmat9(w, x, y, z)
        C[i, 0, 0], C[i, 0, 1], C[i, 0, 2] = r00 * 1.0, r01 * -1.0, r02 * -1.0
        C[i, 1, 0], C[i, 1, 1], C[i, 1, 2] = r10 * -1.0, r11 * 1.0, r12 * 1.0
        C[i, 2, 0], C[i, 2, 1], C[i, 2, 2] = r20 * -1.0, r21 * 1.0, r22 * 1.0
        vx, vy, vz = qvel[6 * i], qvel[6 * i + 1], qvel[6 * i + 2]
        v_b[i, 0] = (r00 * vx + r10 * vy + r20 * vz) * 1.0
        v_b[i, 1] = (r01 * vx + r11 * vy + r21 * vz) * -1.0
        v_b[i, 2] = (r02 * vx + r12 * vy + r22 * vz) * -1.0
        w_b[i, 0] = qvel[6 * i + 3] * 1.0
        w_b[i, 1] = qvel[6 * i + 4] * -1.0
        w_b[i, 2] = qvel[6 * i + 5] * -1.0
        mj_pos_to_ned(qpos, i, pos[i])
        q[i, 0], q[i, 1], q[i, 2], q[i, 3] = w * 1.0, x * 1.0, y * -1.0, z * -1.0


@numba.njit(cache=True, nogil=True)
def truth_derived(q, v_b, w_b, nu_dot, v_c_b, g, C, v_water, vdot, a_in, f_sp, wdot, cur):
    """TruthRecorder.result's derived fields for samples [K, N] (FRD/NED, SI): C_nb from q_nb as
    frames.quat_to_rotmat, v_water = v_b − v_c,b, v̇ and ω̇ from ν̇, a = v̇ + ω × v, specific force
    a − g C_nbᵀ e_z, current NED = C_nb v_c,b. Same operations in the same order as the numpy
    expressions they replace (bit-identical, tests/dynamics/test_truth.py)."""
    for k in range(q.shape[0]):
        for i in range(q.shape[1]):
            w, x, y, z = q[k, i, 0], q[k, i, 1], q[k, i, 2], q[k, i, 3]
            c = C[k, i]
            c[0, 0], c[0, 1], c[0, 2], c[1, 0], c[1, 1], c[1, 2], c[2, 0], c[2, 1], c[2, 2] = quat_to_rotmat9(
                w, x, y, z
            )
            vx, vy, vz = v_b[k, i, 0], v_b[k, i, 1], v_b[k, i, 2]
            p, qq, r = w_b[k, i, 0], w_b[k, i, 1], w_b[k, i, 2]
            cx = qq * vz - r * vy
            cy = r * vx - p * vz
            cz = p * vy - qq * vx
            ax, ay, az = nu_dot[k, i, 0] + cx, nu_dot[k, i, 1] + cy, nu_dot[k, i, 2] + cz
            ux, uy, uz = v_c_b[k, i, 0], v_c_b[k, i, 1], v_c_b[k, i, 2]
            v_water[k, i, 0], v_water[k, i, 1], v_water[k, i, 2] = vx - ux, vy - uy, vz - uz
            for a in range(3):
                vdot[k, i, a] = nu_dot[k, i, a]
                wdot[k, i, a] = nu_dot[k, i, 3 + a]
                cur[k, i, a] = c[a, 0] * ux + c[a, 1] * uy + c[a, 2] * uz
            a_in[k, i, 0], a_in[k, i, 1], a_in[k, i, 2] = ax, ay, az
            f_sp[k, i, 0] = ax - g * c[2, 0]
            f_sp[k, i, 1] = ay - g * c[2, 1]
            f_sp[k, i, 2] = az - g * c[2, 2]


@numba.njit(cache=True, nogil=True)
def point_specific_force(nu_dot, v, w, down, r, g, out):
    """Specific force [K, N, 3] FRD (m/s²) at lever arm r [3] (m, FRD) from ν̇ [K,N,6], v_b, w_b and
    C_nb's third row [K,N,3]: v̇ + ω × v + ω̇ × r + ω × (ω × r) − g·row, in the order of the numpy
    expression of IMU.result (bit-identical)."""
    rx, ry, rz = r[0], r[1], r[2]
    for k in range(nu_dot.shape[0]):
        for i in range(nu_dot.shape[1]):
            vx, vy, vz = v[k, i, 0], v[k, i, 1], v[k, i, 2]
            p, q, s = w[k, i, 0], w[k, i, 1], w[k, i, 2]
            dp, dq, ds = nu_dot[k, i, 3], nu_dot[k, i, 4], nu_dot[k, i, 5]
            # w × v, ω̇ × r, w × r, w × (w × r)
            a0, a1, a2 = q * vz - s * vy, s * vx - p * vz, p * vy - q * vx
            b0, b1, b2 = dq * rz - ds * ry, ds * rx - dp * rz, dp * ry - dq * rx
            e0, e1, e2 = q * rz - s * ry, s * rx - p * rz, p * ry - q * rx
            c0, c1, c2 = q * e2 - s * e1, s * e0 - p * e2, p * e1 - q * e0
            out[k, i, 0] = nu_dot[k, i, 0] + a0 + b0 + c0 - g * down[k, i, 0]
            out[k, i, 1] = nu_dot[k, i, 1] + a1 + b1 + c1 - g * down[k, i, 1]
            out[k, i, 2] = nu_dot[k, i, 2] + a2 + b2 + c2 - g * down[k, i, 2]
