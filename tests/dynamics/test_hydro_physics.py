"""Hydrodynamic terms against computations that do not use HydroModel.

Each check is written out from the formula and the vehicle file's parameters
(closed-form integrals, hand-evaluated coefficients, Fossen's published
simulator figures), so a wrong term in the model fails here even where the
model agrees with itself (steady.solve_steady is built on HydroModel).
tests/mutations.py applies deliberate errors to the model and the compiled
kernel and lists which of these tests catch each one.
"""

import math

import numpy as np
import pytest

from auvsim import frames
from auvsim.dynamics.hydrodynamics import HydroModel, crossflow_points
from auvsim.dynamics.kernel import forcing, kernel_params
from auvsim.dynamics.validate import validation_runs
from auvsim.vehicles.loader import load_vehicle


def crossflow_exact(L, k, v, r):
    """Y and N of −k ∫ s|s| dx, s = v + x r, over x in [−L/2, L/2] (constant cross-section), closed form.

    With ds = r dx: ∫ s|s| dx = [|s|³/3]/r and ∫ x s|s| dx = [s³|s|/4 − v|s|³/3]/r²."""
    if abs(r) < 1e-12:
        return -k * L * v * abs(v), 0.0
    a, b = v - r * L / 2, v + r * L / 2
    F = (abs(b) ** 3 - abs(a) ** 3) / 3 / r
    T = ((b**3 * abs(b) - a**3 * abs(a)) / 4 - v * (abs(b) ** 3 - abs(a) ** 3) / 3) / r**2
    return -k * F, -k * T


def _forces(hm, nu_r, act=(0.0, 0.0, 0.0)):
    """External forces of the numpy model and of the compiled kernel at one water-relative state
    (the kernel's rigid-body, damping and restoring parts removed by evaluating them at zero)."""
    tau_np = hm.external_forces(np.asarray([nu_r], float), np.asarray([act], float))[0]
    return tau_np, _kernel_external(hm, nu_r, act)


def _kernel_external(hm, nu_r, act):
    """τ_ext of the kernel: M ν̇ + C(ν)ν + D ν + g from the kernel's ν̇ minus the non-external terms
    computed by the numpy model (level attitude, no current)."""
    N = 1
    C = np.eye(3)[None]
    v_b = np.asarray([nu_r[:3]], float)
    w_b = np.asarray([nu_r[3:]], float)
    qpos = np.concatenate([[0, 0, 0], frames.quat_nb_to_mj(np.array([[1.0, 0, 0, 0]]))[0]])
    qvel = np.concatenate([frames.ned_to_mj(v_b)[0], frames.ned_to_mj(w_b)[0]])
    outs = (np.empty((N, 6)), np.empty((N, 3, 3)), np.empty((N, 3)), np.empty((N, 3)), np.empty((N, 3)))
    forcing(
        qpos, qvel, np.asarray(act, float), np.zeros((1, 3)), np.zeros((1, 6)), *kernel_params(hm), np.zeros(6), *outs
    )
    nu = np.concatenate([v_b, w_b], 1)
    rest = (
        hm.coriolis(hm.M_rb_T, hm._E_flat, nu)
        + hm.coriolis(hm.M_a_T, hm._E_a_flat, nu)
        + hm.damping(nu)
        + hm.restoring(C)
    )
    return (outs[0] @ hm.M.T + rest)[0]


@pytest.mark.parametrize("name", ["snapir_a18d"])
@pytest.mark.parametrize("v,r", [(0.3, 0.0), (0.0, 0.2), (0.2, 0.05), (-0.1, 0.15), (0.4, -0.3)])
def test_midpoint_crossflow_equals_the_integral(name, v, r):
    """Physical vehicles: sway force and yaw moment of the strips within 0.5 % of the closed form."""
    veh = load_vehicle(name)
    h = veh.hydro
    assert h["hydro_crossflow_quadrature"] == "midpoint"
    hm = HydroModel(veh)
    hm.CL_beta = 0.0  # the side lift (tested by hand below) also depends on v; isolate the cross-flow
    k = 0.5 * h["hydro_rho"] * h["hydro_hull_diameter"] * h["hydro_crossflow_cd"]
    Y, N = crossflow_exact(h["hydro_hull_length"], k, v, r)
    for tau in _forces(hm, [0.0, v, 0.0, 0.0, 0.0, r]):
        assert tau[1] == pytest.approx(Y, rel=5e-3)
        if abs(N) > 1e-9:
            assert tau[5] == pytest.approx(N, rel=5e-3)
        else:
            assert abs(tau[5]) < 1e-9 * abs(Y)  # symmetric strips: pure sway gives no yaw moment
    # the heave/pitch cross-flow is the same integral with (w, −q) in place of (v, r); the hull's
    # lift and drag depend on w but not on q, so they cancel in the difference of two pitch rates
    Z1, M1 = crossflow_exact(h["hydro_hull_length"], k, v, -r)
    Z0, M0 = crossflow_exact(h["hydro_hull_length"], k, v, 0.0)
    for t1, t0 in zip(_forces(hm, [0.0, 0.0, v, 0.0, r, 0.0]), _forces(hm, [0.0, 0.0, v, 0.0, 0.0, 0.0])):
        if abs(Z1 - Z0) > 1e-9:
            assert t1[2] - t0[2] == pytest.approx(Z1 - Z0, rel=5e-3)
        if abs(M1) > 1e-9:
            assert t1[4] - t0[4] == pytest.approx(-(M1 - M0), rel=5e-3)


def test_fossen_crossflow_is_his_21_point_sum():
    """REMUS in Fossen mode: Y = −Σ ½ρ D Cd dx (v + x_k r)|v + x_k r| over x_k = −L/2 + k L/20, k = 0…20,
    N = −Σ x_k (…), written out at the state of the issue (u = 2.5, v = 0.1, r = 0.1) with u's parts
    (hull drag) confined to X."""
    hm = HydroModel(load_vehicle("remus100_fossen"))
    rho, D, Cd, L = 1026.0, 0.19, 1.1977, 1.6
    dx = L / 20
    Y = N = 0.0
    for k in range(21):
        x = -L / 2 + k * dx
        s = 0.1 + x * 0.1
        Y -= 0.5 * rho * D * Cd * dx * s * abs(s)
        N -= 0.5 * rho * D * Cd * dx * x * s * abs(s)
    for tau in _forces(hm, [2.5, 0.1, 0.0, 0.0, 0.0, 0.1]):
        assert tau[1] == pytest.approx(Y, rel=1e-12)
        assert tau[5] == pytest.approx(N, rel=1e-12)
    # pure sway: Fossen's asymmetric points give a yaw moment (bow strip at +L/2, no stern image)
    assert abs(_forces(hm, [0.0, 0.1, 0, 0, 0, 0])[0][5]) > 0


def test_quadrature_rules_converge_to_the_integral():
    L, r = 5.5, 0.2
    exact = crossflow_exact(L, 1.0, 0.0, r)[1]
    errs = []
    for n in (10, 20, 40, 80):
        x, dx = crossflow_points(L, n, "midpoint")
        s = x * r
        errs.append(abs(-(x * s * np.abs(s)).sum() * dx - exact) / abs(exact))
    # second order: halving dx quarters the error
    for a, b in zip(errs, errs[1:]):
        assert 3.9 < a / b < 4.1
    x, dx = crossflow_points(L, 20, "fossen")
    assert len(x) == 21 and x[0] == -L / 2 and x[-1] == pytest.approx(L / 2)
    with pytest.raises(ValueError, match="unknown cross-flow quadrature"):
        crossflow_points(L, 20, "trapezoid")


@pytest.mark.parametrize("name", ["remus100_fossen", "snapir_a18d"])
def test_fin_forces_by_hand(name):
    """Rudder and stern planes at u = 2, v = 0.3, w = 0.2, δr = 0.1, δs = −0.05 rad: Y_r = −½ρA_r CL_r (u²+v²) δr,
    Z_s = −½ρA_s CL_s (u²+w²) δs, N = x_r Y_r, M = −x_s Z_s, X gains Y_r δr + Z_s δs (the lift's projection)
    and the fin drag −½ρ cd (A_r (u²+v²) δr² + A_s (u²+w²) δs²) (cd = hydro_fin_drag_cd, 0 for Fossen's REMUS).
    The hull and cross-flow parts at the same state are removed by the run with the fins centred."""
    veh = load_vehicle(name)
    h = veh.hydro
    hm = HydroModel(veh)
    rho = h["hydro_rho"]
    Ar, CLr, xr = h["hydro_rudder"]
    As, CLs, xs = h["hydro_stern_planes"]
    cd = h["hydro_fin_drag_cd"]
    u, v, w, dr, ds = 2.0, 0.3, 0.2, 0.1, -0.05
    Yr = -0.5 * rho * Ar * CLr * (u * u + v * v) * dr
    Zs = -0.5 * rho * As * CLs * (u * u + w * w) * ds
    Xd = -0.5 * rho * cd * (Ar * (u * u + v * v) * dr * dr + As * (u * u + w * w) * ds * ds)
    state = [u, v, w, 0.0, 0.0, 0.0]
    for with_fins, without in zip(_forces(hm, state, (dr, ds, 0.0)), _forces(hm, state)):
        d = with_fins - without
        np.testing.assert_allclose(d, [Yr * dr + Zs * ds + Xd, Yr, Zs, 0.0, -xs * Zs, xr * Yr], rtol=1e-12, atol=1e-12)
    assert xr * Yr > 0  # positive rudder yaws to starboard
    if name == "snapir_a18d":
        assert cd > 0 and abs(Xd) > 0.5 * abs(Yr * dr)  # the fitted fin drag matters at this state
    else:
        assert cd == 0  # Fossen's model


def _hull_by_hand(h):
    """(ρ, S, d, A, CLα, cross-flow length) from the file's fields: aspect ratio A = d²/S, the
    low-aspect-ratio lift slope CLα = πA/(1 + √(1 + (A/2)²)), and the length the strip rule
    integrates (L, or L(n + 1)/n for Fossen's n + 1 full-weight points)."""
    rho, S, d = h["hydro_rho"], h["hydro_hull_ref_area"], h["hydro_hull_diameter"]
    A = d * d / S
    CLa = math.pi * A / (1 + math.sqrt(1 + (A / 2) ** 2))
    n = int(h["hydro_crossflow_strips"])
    length = h["hydro_hull_length"] * ((n + 1) / n if h["hydro_crossflow_quadrature"] == "fossen" else 1.0)
    return rho, S, d, A, CLa, length


@pytest.mark.parametrize("name", ["remus100_fossen", "snapir_a18d"])
def test_hull_lift_and_drag_by_hand(name):
    """No sway or rotation, angle of attack α = atan(w/u): X = −cos α·D + sin α·L, Z = −sin α·D − cos α·L + Z_cf
    with L = ½ρU²S·CLα α, CLα = πA/(1 + √(1 + (A/2)²)), A = d²/S, D = ½ρU²S (CD0 + CL²/(π e A)), and the
    heave cross-flow Z_cf = −½ρ d Cd w|w| × (length the rule integrates)."""
    veh = load_vehicle(name)
    h = veh.hydro
    hm = HydroModel(veh)
    rho, S, d, A, CLa, length = _hull_by_hand(h)
    u, w = 2.0, 0.15
    alpha, U2 = math.atan2(w, u), u * u + w * w
    CL = CLa * alpha
    CD = h["hydro_hull_cd0"] + CL * CL / (math.pi * h["hydro_hull_oswald"] * A)
    Lf, Df = 0.5 * rho * U2 * S * CL, 0.5 * rho * U2 * S * CD
    Zcf = -0.5 * rho * d * h["hydro_crossflow_cd"] * w * abs(w) * length
    for tau in _forces(hm, [u, 0.0, w, 0.0, 0.0, 0.0]):
        assert tau[0] == pytest.approx(-math.cos(alpha) * Df + math.sin(alpha) * Lf, rel=1e-12)
        assert tau[2] == pytest.approx(-math.sin(alpha) * Df - math.cos(alpha) * Lf + Zcf, rel=1e-12)
        assert tau[0] < 0 and tau[2] < 0  # drag opposes u, lift opposes w


@pytest.mark.parametrize("name", ["remus100_fossen", "snapir_a18d"])
def test_hull_side_lift_and_drag_by_hand(name):
    """Pure sideslip β = atan(v/u), no rotation: the horizontal-plane hull lift L_h = ½ρU²S·k·CLα·β
    (k = hydro_hull_sway_lift; 0 for Fossen's REMUS) and its induced drag D_h = ½ρU²S·(k CLα β)²/(π e A):
    X = −½ρU²S·CD0 + sin β·L_h − cos β·D_h, Y = −cos β·L_h − sin β·D_h + Y_cf, N from cross-flow only,
    with Y_cf = −½ρ d Cd v|v| × (length the rule integrates)."""
    veh = load_vehicle(name)
    h = veh.hydro
    hm = HydroModel(veh)
    rho, S, d, A, CLa, length = _hull_by_hand(h)
    k = h["hydro_hull_sway_lift"]
    u, v = 2.0, 0.3
    beta, q = math.atan2(v, u), 0.5 * rho * (u * u + v * v) * S
    Lh = q * k * CLa * beta
    Dh = q * (k * CLa * beta) ** 2 / (math.pi * h["hydro_hull_oswald"] * A)
    Ycf = -0.5 * rho * d * h["hydro_crossflow_cd"] * v * abs(v) * length
    for tau in _forces(hm, [u, v, 0.0, 0.0, 0.0, 0.0]):
        assert tau[0] == pytest.approx(-q * h["hydro_hull_cd0"] + math.sin(beta) * Lh - math.cos(beta) * Dh, rel=1e-12)
        assert tau[1] == pytest.approx(-math.cos(beta) * Lh - math.sin(beta) * Dh + Ycf, rel=1e-12)
        assert abs(tau[5]) < 1e-9 * abs(Ycf)  # symmetric strips: no yaw moment from pure sway
    if name == "snapir_a18d":
        assert k > 0 and abs(Lh) > 0.2 * abs(Ycf)  # the fitted side lift matters at this state


@pytest.mark.parametrize("name", ["remus100_fossen", "snapir_a18d"])
def test_propeller_thrust_and_roll_torque_by_hand(name):
    """X = (1 − t)·ρD⁴·(K_T0 + (K_Tm − K_T0)/J_max·J)·n² − hull drag, K = ρD⁵(K_Q0 + …)n²·(roll fraction),
    J = wake·u/(n D), n in rev/s, at u = 1.5 m/s and 80 % of the rpm limit."""
    veh = load_vehicle(name)
    h = veh.hydro
    hm = HydroModel(veh)
    rho, Dp = h["hydro_rho"], h["hydro_prop_diameter"]
    rpm = 0.8 * h["hydro_prop_max_rpm"]
    n, u = rpm / 60, 1.5
    J = h["hydro_prop_wake_factor"] * u / (n * Dp)
    KT0, KTm = h["hydro_prop_kt"]
    KQ0, KQm = h["hydro_prop_kq"]
    X = (1 - h["hydro_prop_thrust_deduction"]) * rho * Dp**4 * (KT0 + (KTm - KT0) / h["hydro_prop_jmax"] * J) * n * n
    K = h["hydro_prop_roll_torque_fraction"] * rho * Dp**5 * (KQ0 + (KQm - KQ0) / h["hydro_prop_jmax"] * J) * n * n
    state = [u, 0.0, 0.0, 0.0, 0.0, 0.0]
    for on, off in zip(_forces(hm, state, (0.0, 0.0, rpm)), _forces(hm, state)):
        np.testing.assert_allclose(on - off, [X, 0, 0, K, 0, 0], rtol=1e-12, atol=1e-9)
        assert X > 0


@pytest.fixture(scope="module")
def remus_figures():
    return validation_runs("remus100_fossen")[0]


def test_remus_reproduces_fossens_simulator(remus_figures):
    """Fossen's Python Vehicle Simulator, remus100 from rest at 1525 rpm (forward Euler, 0.02 s),
    as measured for the hydrodynamics issue: surge 2.5536 m/s, roll 1.019°, yaw rate 5.900 °/s and
    diameter 49.10 m at rudder +10°, pitch −20.86° at stern planes +5°. Within 0.5 % (angles 0.05°)."""
    f = remus_figures
    assert f["steady_surge_mps"] == pytest.approx(2.5536, rel=5e-3)
    assert f["steady_roll_deg"] == pytest.approx(1.019, abs=0.05)
    assert f["steady_yaw_rate_degps"] == pytest.approx(5.900, rel=5e-3)
    assert f["turning_diameter_m"] == pytest.approx(49.10, rel=5e-3)
    assert f["steady_pitch_deg"] == pytest.approx(-20.86, abs=0.05)


@pytest.mark.parametrize("name", ["remus100_fossen", "snapir_a18d"])
def test_damping_by_hand(name):
    """D(ν)ν = d_lin ∘ fade ∘ ν + d_quad ∘ |ν| ∘ ν with d_lin = [M11/T_surge, M22/T_sway, M33/T_heave,
    2ζ_r ω_r M44, 2ζ_p ω_p M55, M66/T_yaw], ω = √((W z_g − B z_b)/M_ii), fade e^(−k U) on surge and sway
    (Fossen's remus100 structure), from the file's fields. (The kernel is held to the numpy model by
    test_hydrodynamics.test_compiled_kernel_matches_numpy.)"""
    veh = load_vehicle(name)
    h = veh.hydro
    hm = HydroModel(veh)
    Md = np.diag(veh.M)
    Ts, Tsw, Th, Ty = h["hydro_lin_damp_time_constants"]
    zr, zp = h["hydro_lin_damp_zeta"]
    bg = veh.weight_n * veh.r_cg_frd_m[2] - h["hydro_buoyancy"] * h["hydro_r_cb"][2]
    d_lin = np.array(
        [
            Md[0] / Ts,
            Md[1] / Tsw,
            Md[2] / Th,
            2 * zr * math.sqrt(bg / Md[3]) * Md[3],
            2 * zp * math.sqrt(bg / Md[4]) * Md[4],
            Md[5] / Ty,
        ]
    )
    nu = np.array([1.2, -0.3, 0.2, 0.4, -0.1, 0.25])
    U = math.sqrt(1.2**2 + 0.3**2 + 0.2**2)
    fade = np.array([math.exp(-h["hydro_lin_damp_speed_decay"] * U)] * 2 + [1.0] * 4)
    expected = d_lin * fade * nu + h["hydro_quad_damping"] * np.abs(nu) * nu
    np.testing.assert_allclose(hm.damping(nu[None])[0], expected, rtol=1e-12)
    if name == "snapir_a18d":
        assert h["hydro_quad_damping"][3] > 0  # the quadratic term is exercised


@pytest.mark.parametrize("munk", [0.0, 1.0])
def test_a_vehicle_moving_with_the_water_stays_with_it_while_it_turns(munk):
    """Uniform current, water-relative velocity zero, yawing at r: the vehicle must keep moving with
    the water, v̇_b = −ω × v_b (the body-frame image of a constant NED velocity), whatever its added mass.
    This needs the M_A ν̇_c term: without it the added mass would resist the rotation of v_c in the
    body frame. With the Munk terms on, it also needs the added-mass Coriolis term on the water-relative
    velocity: C_A(ν_r) ν_r = 0 here, while C_A(ν) ν would add ω × (A v) and a Munk moment. Snapir
    (symmetric midpoint strips: pure yaw gives no sway force); x and y only (it is positively buoyant)."""
    veh = load_vehicle("snapir_a18d")
    veh.hydro["hydro_munk_moments"] = munk
    hm = HydroModel(veh)
    yaw = 0.7
    q = frames.euler_to_quat(0.0, 0.0, yaw)
    C = frames.quat_to_rotmat(q[None])
    v_c_ned = np.array([[0.4, -0.2, 0.0]])
    v_b = np.einsum("nji,nj->ni", C, v_c_ned)
    w_b = np.array([[0.0, 0.0, 0.2]])
    expected = -np.cross(w_b, v_b)[0]
    nu_dot, _ = hm.accelerations(C, v_b, w_b, v_b.copy(), np.zeros((1, 3)))
    np.testing.assert_allclose(nu_dot[0, :2], expected[:2], rtol=1e-9, atol=1e-12)
    # the compiled kernel
    qpos = np.concatenate([[0, 0, 0], frames.quat_nb_to_mj(q[None])[0]])
    qvel = np.concatenate([frames.ned_to_mj(v_c_ned)[0], frames.ned_to_mj(w_b)[0]])
    outs = (np.empty((1, 6)), np.empty((1, 3, 3)), np.empty((1, 3)), np.empty((1, 3)), np.empty((1, 3)))
    forcing(qpos, qvel, np.zeros(3), v_c_ned, np.zeros((1, 6)), *kernel_params(hm), np.zeros(6), *outs)
    np.testing.assert_allclose(outs[0][0, :2], expected[:2], rtol=1e-9, atol=1e-12)
    assert np.abs(expected[:2]).max() > 0.05
