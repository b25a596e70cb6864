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
