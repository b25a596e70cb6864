"""Compiled strapdown propagation of the INS/DVL filter (navigation.filter) over a run of IMU samples.

Between two measurements the filter only mechanises and propagates its covariance, 100 times a
second; in numpy that cost about 160 µs per sample (a 120 s run took 2.4 s), compiled here a
few µs. The equations are those of the filter's module doc (Groves ch. 14, psi-angle error
state δp, δv, ψ, δb_a, δb_g; flat-Earth NED, gravity g along +z, body FRD):

    samples (f, ω at k, k+1, interval h): ω̄ h = the fourth-order rule
        h (−ω_k−1 + 13 ω_k + 13 ω_k+1 − ω_k+2)/24 (quadratic at the run's ends; the trapezoid
        without neighbours), C ← C exp(ω̄ h + (ω_k × ω_k+1) h²/12),
        v ← v + h (a_k + a_k+1)/2 with a = C (f − b_a) + g, p ← p + h (v_k + v_k+1)/2
    increments (Δθ, Δv over the interval, body axes at its start):
        C1 = C0 exp(Δθ − b_g h), v1 = v0 + C0 (Δv − b_a h) + g h, p1 = p0 + h (v0 + v1)/2
    covariance: Φ = I + F h + (F h)²/2 with F[δp,δv] = I, F[δv,ψ] = −[(C f)×], F[δv,δb_a] = −C,
        F[ψ,δb_g] = −C; P ← Φ P Φᵀ + Q, Q the white noise (σ² h per axis, in NED) and the bias
        random walks (σ_rw² h).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


@numba.njit(cache=True)
def exp_so3(phi):
    """Rotation matrix of the rotation vector phi [rad] (Rodrigues; second order below 1e-9 rad)."""
    th = np.sqrt(phi[0] ** 2 + phi[1] ** 2 + phi[2] ** 2)
    K = _skew(phi)
    KK = K @ K
    if th < 1e-9:
        return np.eye(3) + K + 0.5 * KK
    return np.eye(3) + np.sin(th) / th * K + (1.0 - np.cos(th)) / th**2 * KK


@numba.njit(cache=True)
def _covariance(P, C0, fn, h, noise):
    """P ← Φ P Φᵀ + Q for one interval of h seconds; fn = C0 (f − b_a) [3] in NED. noise: white
    accelerometer and gyro σ at the IMU rate, accelerometer and gyro bias random walk densities.
    P [15 + m, 15 + m]: the last m states are clones of earlier ones (no dynamics, no noise)."""
    F = np.zeros((15, 15))
    for a in range(3):
        F[a, 3 + a] = 1.0
    S = _skew(fn)
    for a in range(3):
        for b in range(3):
            F[3 + a, 6 + b] = -S[a, b]
            F[3 + a, 9 + b] = -C0[a, b]
            F[6 + a, 12 + b] = -C0[a, b]
    Phi = np.eye(15) + F * h + 0.5 * (F @ F) * h * h
    CC = C0 @ C0.T
    out = Phi @ np.ascontiguousarray(P[:15, :15]) @ Phi.T
    for a in range(3):
        for b in range(3):
            out[3 + a, 3 + b] += CC[a, b] * (noise[0] ** 2 * h) * h
            out[6 + a, 6 + b] += CC[a, b] * (noise[1] ** 2 * h) * h
        out[9 + a, 9 + a] += noise[2] ** 2 * h
        out[12 + a, 12 + a] += noise[3] ** 2 * h
    P[:15, :15] = out
    if P.shape[0] > 15:  # cloned states (ErrorStateEKF.clone_velocity): constant, so only their cross terms move
        X = Phi @ np.ascontiguousarray(P[:15, 15:])
        P[:15, 15:] = X
        P[15:, :15] = X.T


@numba.njit(cache=True)
def propagate_run(k0, k1, t, f, w, dtheta, dv, increments, fourth_order, g, noise, p, v, C, ba, bg, P, rec):
    """Mechanise from IMU sample k0 to k1 (in place: p, v [3] NED, C [3, 3] body to NED, P [15, 15],
    or [15 + m, 15 + m] with m cloned states; biases ba, bg [3] body, read only) from the samples f, w [K, 3] or, with `increments`, from
    dtheta, dv [K, 3] (row k: the interval ending at sample k). fourth_order: the rotation rule with
    the neighbouring rate samples (else the trapezoid). g [3] NED gravity; noise as _covariance.
    rec = (positions, velocities [K, 3] NED, P diagonals [K, 15], position-velocity blocks [K, 6, 6],
    attitudes C_nb [K, 3, 3]): rows k0+1..k1 written (a record of length 0: not kept)."""
    n = t.shape[0]
    positions, velocities, diagonals, blocks, attitudes = rec
    for k in range(k0, k1):
        h = t[k + 1] - t[k]
        C0 = C.copy()
        if increments:
            C1 = C0 @ exp_so3(dtheta[k + 1] - bg * h)
            v1 = v + C0 @ (dv[k + 1] - ba * h) + g * h
            fn = C0 @ (dv[k + 1] / h - ba)
        else:
            wb0, wb1 = w[k] - bg, w[k + 1] - bg
            if fourth_order and k > 0 and k + 2 < n:
                mean = (13.0 * (wb0 + wb1) - (w[k - 1] - bg) - (w[k + 2] - bg)) / 24.0
            elif fourth_order and k + 2 < n:  # first interval: quadratic through k, k+1, k+2
                mean = (5.0 * wb0 + 8.0 * wb1 - (w[k + 2] - bg)) / 12.0
            elif fourth_order and k > 0:  # last interval: quadratic through k-1, k, k+1
                mean = (8.0 * wb0 + 5.0 * wb1 - (w[k - 1] - bg)) / 12.0
            else:
                mean = 0.5 * (wb0 + wb1)
            phi = mean * h + np.cross(wb0, wb1) * h * h / 12.0
            C1 = C0 @ exp_so3(phi)
            fn = C0 @ (f[k] - ba)
            a0 = fn + g
            a1 = C1 @ (f[k + 1] - ba) + g
            v1 = v + 0.5 * h * (a0 + a1)
        p[:] = p + 0.5 * h * (v + v1)
        v[:] = v1
        C[:, :] = C1
        _covariance(P, C0, fn, h, noise)
        if positions.shape[0]:
            positions[k + 1] = p
            velocities[k + 1] = v
        if diagonals.shape[0]:
            for a in range(15):
                diagonals[k + 1, a] = P[a, a]
            blocks[k + 1] = P[:6, :6]
        if attitudes.shape[0]:
            attitudes[k + 1] = C
