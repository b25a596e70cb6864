"""Force-model components against independent closed forms, and the compiled kernel against numpy."""

import numpy as np
import pytest

from auvsim import frames
from auvsim.dynamics.hydrodynamics import HydroModel, m2c
from auvsim.dynamics.kernel import forcing, kernel_params
from auvsim.vehicles.loader import load_vehicle


def fossen_gvect(W, B, theta, phi, r_bg, r_bb):
    """Fossen's closed-form restoring vector g(η) (Handbook eq. 4.6)."""
    sth, cth, sphi, cphi = np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi)
    xg, yg, zg = r_bg
    xb, yb, zb = r_bb
    return np.array(
        [
            (W - B) * sth,
            -(W - B) * cth * sphi,
            -(W - B) * cth * cphi,
            -(yg * W - yb * B) * cth * cphi + (zg * W - zb * B) * cth * sphi,
            (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cphi,
            -(xg * W - xb * B) * cth * sphi - (yg * W - yb * B) * sth,
        ]
    )


@pytest.mark.parametrize("name", ["remus100_fossen", "snapir_a18d"])
def test_restoring_matches_fossen_closed_form(name):
    hm = HydroModel(load_vehicle(name))
    hm.r_b = np.array([0.01, -0.02, 0.005])  # off-centre CB and W != B (snapir) exercise every term
    hm.r_g = np.array([-0.03, 0.01, 0.04])
    rng = np.random.default_rng(0)
    ang = rng.uniform(-1.2, 1.2, (50, 3))
    C = frames.euler_to_rotmat(ang[:, 0], ang[:, 1], ang[:, 2])
    g = hm.restoring(C)
    ref = np.array([fossen_gvect(hm.W, hm.B, th, ph, hm.r_g, hm.r_b) for ph, th, _ in ang])
    np.testing.assert_allclose(g, ref, rtol=1e-12, atol=1e-9)


def test_coriolis_is_skew_and_matches_kirchhoff():
    v = load_vehicle("remus100_fossen")
    rng = np.random.default_rng(1)
    for _ in range(20):
        nu = rng.normal(size=6)
        C = m2c(v.M_rb, nu)
        np.testing.assert_allclose(C, -C.T, atol=1e-14)  # skew-symmetric: does no work
        # Kirchhoff: C(ν)ν = [ω × p, v × p + ω × h] with [p, h] = M ν
        ph = v.M_rb @ nu
        ref = np.concatenate([np.cross(nu[3:], ph[:3]), np.cross(nu[:3], ph[:3]) + np.cross(nu[3:], ph[3:])])
        np.testing.assert_allclose(C @ nu, ref, rtol=1e-12, atol=1e-12)


def test_propeller_and_fin_forces_match_formulas():
    v = load_vehicle("remus100_fossen")
    hm = HydroModel(v)
    rho, D = 1026.0, 0.14
    n, U = 1525 / 60, 2.0
    Ja = 0.944 * U / (n * D)
    KT = 0.4566 + (0.1798 - 0.4566) / 0.6632 * Ja
    KQ = 0.0700 + (0.0312 - 0.0700) / 0.6632 * Ja
    X, Q = hm.propeller(np.array([1525.0]), np.array([U]))
    assert X[0] == pytest.approx(rho * D**4 * KT * n * n, rel=1e-12)
    assert Q[0] == pytest.approx(rho * D**5 * KQ * n * n, rel=1e-12)
    # reverse: K_T0 only
    X, _ = hm.propeller(np.array([-600.0]), np.array([U]))
    assert X[0] == pytest.approx(-rho * D**4 * 0.4566 * (10.0) ** 2, rel=1e-12)
    # rudder at u = 2: Y = −½ρU²·A·CL·δ, N = x_r·Y
    nu_r = np.array([[2.0, 0, 0, 0, 0, 0]])
    tau = hm.external_forces(nu_r, np.array([[0.1, 0.0, 0.0]]))
    Y = -0.5 * rho * 4.0 * 0.0133 * 0.5 * 0.1
    assert tau[0, 1] == pytest.approx(Y, rel=1e-12)
    assert tau[0, 5] == pytest.approx(-0.8 * Y, rel=1e-12)
    assert tau[0, 5] > 0  # positive rudder turns to starboard


def test_crossflow_damps_pitch_and_yaw():
    hm = HydroModel(load_vehicle("remus100_fossen"))
    for col in (4, 5):
        nu = np.zeros((1, 6))
        nu[0, col] = 0.5
        tau = hm.external_forces(nu, np.zeros((1, 3)))
        assert tau[0, col] < 0, "cross-flow drag must oppose the rotation"


@pytest.mark.parametrize("name,munk", [("remus100_fossen", 0), ("snapir_a18d", 0), ("remus100_fossen", 1)])
def test_compiled_kernel_matches_numpy(name, munk):
    v = load_vehicle(name)
    v.hydro["hydro_munk_moments"] = float(munk)
    hm = HydroModel(v)
    rng = np.random.default_rng(2)
    N = 40
    q_nb = rng.normal(size=(N, 4))
    q_nb /= np.linalg.norm(q_nb, axis=1, keepdims=True)
    pos = rng.normal(size=(N, 3))
    C = frames.quat_to_rotmat(q_nb)
    v_b = rng.normal(size=(N, 3)) + [1.5, 0, 0]
    w_b = rng.normal(scale=0.3, size=(N, 3))
    vc = rng.normal(scale=0.3, size=(N, 3))
    act = np.column_stack([rng.uniform(-0.2, 0.2, N), rng.uniform(-0.2, 0.2, N), rng.uniform(-500, 1500, N)])
    tau_ext = rng.normal(size=(N, 6))
    qpos = np.column_stack([frames.ned_to_mj(pos), frames.quat_nb_to_mj(q_nb)]).ravel()
    qvel = np.column_stack([frames.ned_to_mj(np.einsum("nij,nj->ni", C, v_b)), frames.ned_to_mj(w_b)]).ravel()
    qfrc = np.zeros(6 * N)
    outs = (np.empty((N, 6)), np.empty((N, 3, 3)), np.empty((N, 3)), np.empty((N, 3)), np.empty((N, 3)))
    forcing(qpos, qvel, act.ravel(), vc, tau_ext, *kernel_params(hm), qfrc, *outs)
    v_c_b = np.einsum("nji,nj->ni", C, vc)
    nu_dot, tau_rb = hm.accelerations(C, v_b, w_b, v_c_b, act, tau_ext)
    np.testing.assert_allclose(outs[0], nu_dot, rtol=1e-12, atol=1e-12 * np.abs(nu_dot).max())
    np.testing.assert_allclose(outs[1], C, atol=1e-14)
    qf = qfrc.reshape(N, 6)
    f_world = frames.ned_to_mj(np.einsum("nij,nj->ni", C, tau_rb[:, :3]))
    np.testing.assert_allclose(qf[:, :3], f_world, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(qf[:, 3:], frames.ned_to_mj(tau_rb[:, 3:]), rtol=1e-12, atol=1e-10)


def test_munk_switch_changes_only_those_entries():
    v = load_vehicle("remus100_fossen")
    nu = np.array([[1.5, 0.2, 0.3, 0.1, 0.2, 0.3]])
    v.hydro["hydro_munk_moments"] = 1.0
    on = HydroModel(v)
    v.hydro["hydro_munk_moments"] = 0.0
    off = HydroModel(v)
    c_on = on.coriolis(on.M_a_T, on._E_a_flat, nu)[0]
    c_off = off.coriolis(off.M_a_T, off._E_a_flat, nu)[0]
    C = m2c(v.M_a, nu[0])
    for i, j in [(4, 0), (0, 4), (4, 2), (2, 4), (5, 0), (0, 5), (5, 1), (1, 5)]:
        C[i, j] = 0.0
    np.testing.assert_allclose(c_off, C @ nu[0], atol=1e-14)
    np.testing.assert_allclose(c_on, m2c(v.M_a, nu[0]) @ nu[0], atol=1e-14)
    assert not np.allclose(c_on, c_off)


@pytest.mark.parametrize("name", ["remus100_fossen", "snapir_a18d"])
def test_compiled_kernel_bits_do_not_depend_on_the_vehicle_count(name):
    """forcing runs its loops over vehicles as the inner loops (vectorised) from kernel.VECTOR_MIN vehicles
    on, and one vehicle at a time below: each vehicle's outputs must be the same bits either way (what
    keeps datasets bit-identical across batch sizes). Also a vehicle at rest (exact zeros) and an existing
    qfrc to add to."""
    from auvsim.dynamics.kernel import VECTOR_MIN

    hm = HydroModel(load_vehicle(name))
    params = kernel_params(hm)
    rng = np.random.default_rng(5)
    N = 3 * VECTOR_MIN + 3
    q = rng.normal(size=(N, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    qpos = np.column_stack([rng.normal(size=(N, 3)), q]).ravel()
    qvel = (rng.normal(scale=0.5, size=(N, 6)) + [1.5, 0, 0, 0, 0, 0]).ravel()
    act = np.column_stack([rng.uniform(-0.2, 0.2, N), rng.uniform(-0.2, 0.2, N), rng.uniform(-500, 1500, N)])
    vc, tau_ext = rng.normal(scale=0.3, size=(N, 3)), rng.normal(size=(N, 6))
    qvel[:6], act[0], vc[0], tau_ext[0] = 0.0, 0.0, 0.0, 0.0  # vehicle 0 at rest in still water
    qfrc0 = rng.normal(size=6 * N)

    def run(sl):
        n = sl.stop - sl.start
        qfrc = qfrc0[6 * sl.start : 6 * sl.stop].copy()
        outs = (np.empty((n, 6)), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)))
        forcing(
            qpos[7 * sl.start : 7 * sl.stop], qvel[6 * sl.start : 6 * sl.stop], act[sl].ravel(), vc[sl],
            tau_ext[sl], *params, qfrc, *outs,
        )  # fmt: skip
        return [qfrc.reshape(n, 6), *outs]

    together = run(slice(0, N))
    pieces = [run(slice(i, i + 1)) for i in range(N)]  # one at a time
    small = [run(slice(i, min(N, i + VECTOR_MIN - 1))) for i in range(0, N, VECTOR_MIN - 1)]
    for parts in (pieces, small):
        for a, whole in enumerate(together):
            joined = np.concatenate([p[a] for p in parts])
            assert whole.tobytes() == joined.tobytes(), f"output {a} differs in its bits"
