"""Compiled measurement update of the INS/DVL filter (navigation.filter.ErrorStateEKF._update).

The filter applies a depth sample ten times a second, a DVL ping and a heading once a second,
and in an outage a pseudo-measurement per ping; in numpy a depth update costs about 94 µs, most
of it the calls' overhead on 15 × 15 matrices, and the navigation grid makes about 108,000 of them
per scenario. Compiled here, 12 µs (benchmarks/navigation_update.py). The equations are the filter's:

    S = H P Hᵀ + R,  NIS = rᵀ S⁻¹ r  (with a gate: not applied when NIS > gate)
    K = P Hᵀ S⁻¹,  δx = K r,  P ← (I − K H) P (I − K H)ᵀ + K R Kᵀ  (Joseph form)
    p, v, b_a, b_g += their parts of δx;  C ← orth((I + [ψ×]) C)  (ψ = δx[6:9])
    with clones (21 states): v0 += δx[15:18], C0 ← orth((I + [δx[18:21]×]) C0)

orth: the nearest rotation matrix (U Vᵀ of the SVD). H may have 15 columns for a 21-state P
(a measurement of the present states only: zero columns for the clones). `update_numpy` is the
same equations in plain numpy, written out one by one: the reference that
tests/navigation/test_ekf_update.py compares `update` with and benchmarks/navigation_update.py
times it against. Frames and units as the filter's: NED position [m] and velocity [m/s], C_nb
body FRD to NED, biases in body FRD [m/s², rad/s].
"""

from __future__ import annotations

import numba
import numpy as np

from auvsim.frames import skew


@numba.njit(cache=True)
def _orth_rotate(C, psi):
    """orth((I + [ψ×]) C) [3, 3]: the small-angle correction, back onto SO(3) by the SVD."""
    A = np.empty((3, 3))
    for b in range(3):
        A[0, b] = C[0, b] - psi[2] * C[1, b] + psi[1] * C[2, b]
        A[1, b] = psi[2] * C[0, b] + C[1, b] - psi[0] * C[2, b]
        A[2, b] = -psi[1] * C[0, b] + psi[0] * C[1, b] + C[2, b]
    u, _, vt = np.linalg.svd(A)
    return u @ vt


@numba.njit(cache=True)
def update(P, H, R, r, gate, p, v, C, ba, bg, v0, C0):
    """One EKF update (module doc) in place on P [n, n] and the state (p, v [3], C [3, 3], ba, bg [3];
    v0 [3] and C0 [3, 3] the clones when n = 21, ignored otherwise). H [m, 15 or n], R [m, m], r [m].
    gate <= 0: no gate. Returns (NIS, applied)."""
    n = P.shape[0]
    m = H.shape[0]
    Hn = np.zeros((m, n))
    Hn[:, : H.shape[1]] = H
    HP = Hn @ P
    S = HP @ Hn.T + R
    nis = r @ np.linalg.solve(S, r)
    if gate > 0.0 and nis > gate:
        return nis, False
    K = np.linalg.solve(S, HP).T
    dx = K @ r
    IKH = np.eye(n) - K @ Hn
    P[:, :] = IKH @ P @ IKH.T + K @ R @ K.T
    for a in range(3):
        p[a] += dx[a]
        v[a] += dx[3 + a]
        ba[a] += dx[9 + a]
        bg[a] += dx[12 + a]
    C[:, :] = _orth_rotate(C, dx[6:9])
    if n > 15:
        for a in range(3):
            v0[a] += dx[15 + a]
        C0[:, :] = _orth_rotate(C0, dx[18:21])
    return nis, True


def _orth(A):
    u, _, vt = np.linalg.svd(A)
    return u @ vt


def update_numpy(P, H, R, r, gate, p, v, C, ba, bg, v0, C0):
    """`update` in plain numpy (module doc), the same arguments and result, in place."""
    n = P.shape[0]
    H = np.hstack([H, np.zeros((H.shape[0], n - H.shape[1]))])
    S = H @ P @ H.T + R
    nis = float(r @ np.linalg.inv(S) @ r)
    if gate > 0 and nis > gate:
        return nis, False
    K = P @ H.T @ np.linalg.inv(S)
    dx = K @ r
    IKH = np.eye(n) - K @ H
    P[:] = (IKH @ P) @ IKH.T + K @ R @ K.T  # Joseph form
    p += dx[0:3]
    v += dx[3:6]
    ba += dx[9:12]
    bg += dx[12:15]
    C[:, :] = _orth((np.eye(3) + skew(dx[6:9])) @ C)
    if n > 15:
        v0 += dx[15:18]
        C0[:, :] = _orth((np.eye(3) + skew(dx[18:21])) @ C0)
    return nis, True
