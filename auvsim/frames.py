"""Frame conventions and rotations — the one place where MuJoCo's z-up world meets NED.

auvsim works in SNAME/Fossen conventions: world frame NED (x north, y east,
z down), body frame FRD (x forward, y starboard, z down), quaternions as
[w, x, y, z] rotating body vectors into NED (q_nb), Euler angles ZYX
(roll φ, pitch θ, yaw ψ) in radians.

MuJoCo needs z up. Its world is taken as NWU (north, west, up) and each
vehicle body frame as FLU (forward, port, up): both are the NED/FRD frame
turned 180° about x, i.e. the constant matrix T = diag(1, -1, -1). Because T
is its own inverse, every conversion below is a sign flip; nothing else in
auvsim touches MuJoCo's frames.
"""

from __future__ import annotations

import numpy as np

#: diag(1, -1, -1) as a sign vector: NED<->NWU and FRD<->FLU for vectors.
FLIP = np.array([1.0, -1.0, -1.0])
#: sign pattern mapping a quaternion q_nb (FRD->NED) to MuJoCo's (FLU->NWU) and back.
QUAT_FLIP = np.array([1.0, 1.0, -1.0, -1.0])


def ned_to_mj(v_ned: np.ndarray) -> np.ndarray:
    """Vector(s) [..., 3] in NED (or FRD) -> MuJoCo NWU (or FLU); same units."""
    return v_ned * FLIP


mj_to_ned = ned_to_mj  # the flip is an involution


def quat_nb_to_mj(q_nb: np.ndarray) -> np.ndarray:
    """Quaternion(s) [..., 4] body(FRD)->NED  ->  MuJoCo body(FLU)->world(NWU)."""
    return q_nb * QUAT_FLIP


quat_mj_to_nb = quat_nb_to_mj


def quat_to_rotmat(q: np.ndarray) -> np.ndarray:
    """Unit quaternion(s) [..., 4] (w, x, y, z) -> rotation matrices [..., 3, 3]."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def euler_to_rotmat(roll, pitch, yaw) -> np.ndarray:
    """ZYX Euler angles [rad] -> C_nb (body FRD -> NED), shape [..., 3, 3]."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    R = np.empty(np.broadcast(cr, cp, cy).shape + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def rotmat_to_euler(R: np.ndarray) -> np.ndarray:
    """C_nb [..., 3, 3] -> ZYX Euler angles [..., 3] = (roll, pitch, yaw) in rad."""
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    pitch = -np.arcsin(np.clip(R[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def rpy_deg_to_rotmat(rpy_deg) -> np.ndarray:
    """Rotation from ZYX angles [deg] (roll, pitch, yaw): a mounting or a misalignment."""
    r, p, y = np.deg2rad(np.asarray(rpy_deg, float))
    return euler_to_rotmat(r, p, y)


def euler_to_quat(roll, pitch, yaw) -> np.ndarray:
    """ZYX Euler angles [rad] -> unit quaternion q_nb [..., 4] (w, x, y, z)."""
    cr, sr = np.cos(0.5 * np.asarray(roll)), np.sin(0.5 * np.asarray(roll))
    cp, sp = np.cos(0.5 * np.asarray(pitch)), np.sin(0.5 * np.asarray(pitch))
    cy, sy = np.cos(0.5 * np.asarray(yaw)), np.sin(0.5 * np.asarray(yaw))
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix S(a) [..., 3, 3] with S(a) b = a x b."""
    a = np.asarray(a, dtype=float)
    S = np.zeros(a.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -a[..., 2], a[..., 1]
    S[..., 1, 0], S[..., 1, 2] = a[..., 2], -a[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -a[..., 1], a[..., 0]
    return S


def rotvec_to_rotmat(phi: np.ndarray) -> np.ndarray:
    """Rotation matrices [N, 3, 3] for rotation vectors phi [N, 3] (rad), Rodrigues' formula."""
    phi = np.asarray(phi, float)
    th = np.linalg.norm(phi, axis=-1)[..., None, None]
    K = skew(phi)
    small = th < 1e-8
    a = np.where(small, 1.0, np.sin(th) / np.where(small, 1.0, th))
    b = np.where(small, 0.5, (1 - np.cos(th)) / np.where(small, 1.0, th) ** 2)
    return np.eye(3) + a * K + b * (K @ K)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for [..., 3] arrays (faster than np.cross for small batches)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def apply(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R v for stacks R [..., 3, 3], v [..., 3], written elementwise so that each
    vehicle's result never depends on how many vehicles share the array."""
    return np.stack(
        [R[..., i, 0] * v[..., 0] + R[..., i, 1] * v[..., 1] + R[..., i, 2] * v[..., 2] for i in range(3)], axis=-1
    )


def apply_T(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rᵀ v for stacks R [..., 3, 3], v [..., 3] (elementwise, batch-independent)."""
    return np.stack(
        [R[..., 0, i] * v[..., 0] + R[..., 1, i] * v[..., 1] + R[..., 2, i] * v[..., 2] for i in range(3)], axis=-1
    )


def wrap_angle(a):
    """Wrap angle(s) [rad] to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi
