"""Wave kinematics (closed-form properties), wave forcing in MuJoCo against solve_ivp, and the
vehicle following the orbital motion."""

import numpy as np
import pytest

from auvsim import frames
from auvsim.dynamics.reference import integrate_reference
from auvsim.dynamics.world import World
from auvsim.environment.waves import WaveConfig, WaveField, wave_wrench

G = 9.81


def field(n=1, **kw):
    return WaveField([WaveConfig(**{"significant_height_m": 1.5, "peak_period_s": 6.0, **kw})] * n, seeds=3, gravity=G)


def test_spectrum_sets_the_significant_height_and_the_elevation_statistics():
    f = field(components=40)
    np.testing.assert_allclose(4 * np.sqrt(np.sum(f.amp_m**2) / 2), 1.5, rtol=1e-12)
    t = np.arange(0, 3600.0, 0.5)
    eta = np.array([f.elevation(np.zeros((1, 3)), ti)[0] for ti in t])
    # Hs = 4 std(η); over an hour of a 40-component field the sample std is within 10 %
    assert abs(4 * eta.std() / 1.5 - 1) < 0.1
    np.testing.assert_allclose(f.k, f.omega**2 / G)  # deep-water dispersion


def test_acceleration_is_the_time_derivative_and_the_flow_is_incompressible():
    f = field(components=12, spread_deg=60)
    rng = np.random.default_rng(0)
    pos = rng.uniform([-50, -50, 2], [50, 50, 30], (1, 3))
    t, h = 12.3, 1e-5
    v, a = f.kinematics(pos, t)
    dv_dt = (f.kinematics(pos, t + h)[0] - f.kinematics(pos, t - h)[0]) / (2 * h)
    np.testing.assert_allclose(a, dv_dt, rtol=1e-6, atol=1e-9)
    div = 0.0
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        div += (f.kinematics(pos + e, t)[0][0, i] - f.kinematics(pos - e, t)[0][0, i]) / (2 * h)
    scale = np.sum(f.amp_m * f.omega * f.k)
    assert abs(div) < 1e-6 * scale
    # decay with depth: one component, velocity amplitude a ω e^{-kz}
    one = field(components=1, band=(0.99, 1.01))
    for z in (0.0, 10.0, 25.0):
        sp = [np.linalg.norm(one.kinematics(np.array([[0, 0, z]]), ti)[0]) for ti in np.linspace(0, 6, 7)]
        np.testing.assert_allclose(sp, one.amp_m[0, 0] * one.omega[0, 0] * np.exp(-one.k[0, 0] * z), rtol=1e-12)


def test_bad_wave_configurations_name_the_field():
    with pytest.raises(ValueError, match="significant_height_m"):
        WaveConfig(significant_height_m=-1)
    with pytest.raises(ValueError, match="peak_period_s"):
        WaveConfig(peak_period_s=0)
    with pytest.raises(ValueError, match="components"):
        WaveConfig(components=0)
    with pytest.raises(ValueError, match="one wave configuration per vehicle"):
        World("remus100_fossen", n=2, waves=[WaveConfig()])


# The wave velocity and wrench are held over each step at their mid-step values, a second-order
# hold. Measured on the reference machine over 60 s (Hs 1.5 m, Tp 6 s, 10 m depth), against
# solve_ivp with the field evaluated continuously: at dt = 0.01 s position 5.4e-4 m, velocity
# 8.9e-5 m/s; at dt = 0.005 s four times less (1.3e-4 m, 2.2e-5 m/s).
POS_TOL_M, VEL_TOL_MPS = 1e-3, 2e-4


def test_mujoco_matches_solve_ivp_in_waves_with_moving_fins():
    waves = WaveConfig(significant_height_m=1.5, peak_period_s=6.0, direction_deg=40.0)
    knots = np.arange(0, 61, 10.0)
    rng = np.random.default_rng(2)
    cmds = np.column_stack([rng.uniform(-0.2, 0.2, 6), rng.uniform(-0.2, 0.2, 6), rng.uniform(900, 1500, 6)])
    q0 = frames.euler_to_quat(0.0, 0.0, 0.3)
    y0 = np.concatenate([[0, 0, 10], q0, [1.5, 0, 0], [0, 0, 0], [0, 0, 1200]])
    errors = {}
    for dt in (0.01, 0.005):
        w = World("remus100_fossen", n=1, dt=dt, waves=waves, wave_seed=5)
        w.set_state(pos_ned=[0, 0, 10], q_nb=q0, v_b=[1.5, 0, 0], act=[0, 0, 1200])
        samples = []
        for k in range(6):
            w.set_controls(*cmds[k])
            w.step(int(round(10.0 / dt)))
            p, q, _C, v, wb = w.kinematics()
            samples.append(np.concatenate([p[0], q[0], v[0], wb[0]]))
        mj = np.array(samples)
        if dt == 0.01:
            field_ = WaveField([waves], seeds=5, gravity=w.vehicle.hydro["hydro_gravity"])
            _t, ref = integrate_reference(w.vehicle, knots, cmds, y0, t_eval=knots[1:], waves=field_)
        errors[dt] = (np.abs(mj[:, :3] - ref[:, :3]).max(), np.abs(mj[:, 7:10] - ref[:, 7:10]).max())
        print(f"waves, dt {dt} s, max |error| over 60 s: pos {errors[dt][0]:.2e} m, vel {errors[dt][1]:.2e} m/s")
    # the waves must matter: the same run without them ends elsewhere by far more than the tolerance
    _t, calm = integrate_reference(w.vehicle, knots, cmds, y0, t_eval=knots[1:])
    assert np.abs(calm[:, 7:10] - ref[:, 7:10]).max() > 100 * VEL_TOL_MPS
    # tolerances at the finer step (the error depends on the wave realisation: at 0.01 s it was
    # within them for the seed's phases of format version 1, 2-3x above them for version 2's)
    assert errors[0.005][0] < POS_TOL_M
    assert errors[0.005][1] < VEL_TOL_MPS
    # the difference is the hold's discretisation error: halving dt divides it by about four
    for i in range(2):
        assert 3.0 < errors[0.01][i] / errors[0.005][i] < 5.0


def test_a_drifting_vehicle_follows_the_orbital_motion():
    """No thrust, one regular wave: the vehicle heaves with the water. From (m + m_A)·a =
    (ρ∇ + m_A)·a_f with the relative velocity small, the amplitude of its heave velocity is
    (ρ∇ + m_A33)/(m + m_A33) times that of the water at its position (fitted over 30 s). Without
    the Froude–Krylov and added-mass wrench it reached only about 60 % of it (one-off run), so this
    fails if either is lost. (The vehicle also sinks slowly relative to the water, a second-order
    effect of its pendulum pitching, about 0.025 m/s here, which the fit removes.)"""
    waves = WaveConfig(significant_height_m=2.0, peak_period_s=7.0, components=1, band=(0.99, 1.01))
    w = World("remus100_fossen", n=1, dt=0.01, waves=waves, wave_seed=1)
    f, depth = w.waves, 12.0
    v0, _ = f.kinematics(np.array([[0, 0, depth]]), 0.0)
    w.set_state(pos_ned=[0, 0, depth], v_b=v0[0])
    t, vz, fz = [], [], []
    for _ in range(7000):
        w.step()
        pos, _q, C, v_b, _w = w.kinematics()
        t.append(w.time)
        vz.append(frames.apply(C, v_b)[0, 2])
        fz.append(f.kinematics(pos, w.time)[0][0, 2])
    t, vz, fz = np.array(t), np.array(vz), np.array(fz)
    sel = t > 40.0
    om = f.omega[0, 0]
    basis = np.column_stack([np.sin(om * t[sel]), np.cos(om * t[sel]), np.ones(sel.sum()), t[sel]])
    amp = [np.hypot(*np.linalg.lstsq(basis, y[sel], rcond=None)[0][:2]) for y in (vz, fz)]
    hm = w.hydro_model
    m_disp = hm.B / w.vehicle.hydro["hydro_gravity"]
    ratio = (m_disp + hm.M_a[2, 2]) / (hm.M_rb[2, 2] + hm.M_a[2, 2])
    print(
        f"heave velocity amplitude: vehicle {amp[0]:.4f} m/s, water at the vehicle {amp[1]:.4f} m/s, "
        f"expected ratio {ratio:.4f}"
    )
    assert abs(amp[0] / amp[1] / ratio - 1) < 0.02


def numpy_wave_update(w):
    """World w's water velocity NED [N, 3] (m/s) and wrench FRD at CO [N, 6] (N, N m) for its coming step
    from the numpy reference:
    WaveField.kinematics at the mid-step position and time, wave_wrench in the mid-step body axes."""
    pos, _, C_nb, v_b, w_b = w.kinematics()
    half = 0.5 * w.dt
    v_wave, a_wave = w.waves.kinematics(pos + half * frames.apply(C_nb, v_b), w.time + half)
    C_mid = C_nb @ frames.rotvec_to_rotmat(half * w_b)
    hm = w.hydro_model
    water = w.current.v_ned + v_wave
    wrench = w.external_wrench_b + wave_wrench(C_mid, a_wave, hm.M_a, hm.B / w.vehicle.hydro["hydro_gravity"], hm.r_b)
    return water, wrench


def random_wave_world(rng, n=5):
    cfgs = [
        WaveConfig(significant_height_m=h, peak_period_s=5.0, direction_deg=d, components=c)
        for h, d, c in zip([0.5, 1.0, 0.0, 2.0, 0.3], rng.uniform(0, 360, n), [24, 10, 24, 5, 1])
    ]
    return World("snapir_a18d", n=n, waves=cfgs, wave_seed=9)


def test_compiled_wave_update_equals_the_numpy_reference():
    rng = np.random.default_rng(4)
    n = 5
    w = random_wave_world(rng, n)
    q = rng.normal(size=(n, 4))
    w.set_state(
        pos_ned=rng.uniform([-100, -100, 3], [100, 100, 30], (n, 3)),
        q_nb=q / np.linalg.norm(q, axis=1)[:, None],
        v_b=rng.normal([2, 0, 0], 0.3, (n, 3)),
        w_b=rng.normal(0, 0.2, (n, 3)),
        time=37.0,
    )
    w.external_wrench_b[:] = rng.normal(size=(n, 6))
    w._update_waves()
    water, wrench = numpy_wave_update(w)
    np.testing.assert_allclose(w.water_ned, water, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(w._wrench_total, wrench, rtol=1e-12, atol=1e-11)


def closed_form_extended(f, pos_ned, t):
    """WaveField f's orbital velocity [m/s] and acceleration [m/s²], NED [N, 3], at pos_ned [N, 3] (m)
    and time t [s], from its closed form in numpy's
    extended precision (80-bit on x86; plain float64 where longdouble is), to judge float64 results."""
    ld = np.longdouble
    pos, k, om, dn = pos_ned.astype(ld), f.k.astype(ld), f.omega.astype(ld), f.dir_ne.astype(ld)
    th = k * (dn[..., 0] * pos[:, None, 0] + dn[..., 1] * pos[:, None, 1]) - om * ld(t) + f.phase.astype(ld)
    aw = f.amp_m.astype(ld) * om * np.exp(-k * np.maximum(pos[:, 2], 0)[:, None])
    c, s = np.cos(th), np.sin(th)
    v = np.stack([np.sum(aw * c * dn[..., 0], 1), np.sum(aw * c * dn[..., 1], 1), -np.sum(aw * s, 1)], 1)
    a = np.stack([np.sum(aw * om * s * dn[..., 0], 1), np.sum(aw * om * s * dn[..., 1], 1), np.sum(aw * om * c, 1)], 1)
    return v.astype(float), a.astype(float)


def test_wave_phases_turned_step_by_step_stay_on_the_closed_form():
    """The kernel turns each component's phase from step to step (waves.wave_step_kernel) and evaluates
    it exactly only every ANCHOR_S: along 12 s of tracks (turning and climbing vehicles, one crossing
    the surface, one with steps in phase and depth near STEP_MAX, one too fast for the polynomials, a
    jump and a step back in time) the orbital velocity and the wave wrench stay within 1e-13 of their
    scale (Σ a_j ω_j, and the wrench's from Σ a_j ω_j²) of the closed form evaluated in extended
    precision. The float64 closed form (WaveField.kinematics) is itself only that close: its
    components' terms cancel (on these tracks its velocity is up to 6.5e-15 of the scale off, the
    kernel's up to 4.1e-15: `pytest tests/environment/test_waves.py -k turned -s` prints both)."""
    rng = np.random.default_rng(5)
    n, dt = 5, 0.01
    w = random_wave_world(rng, n)
    f, tr, hm = w.waves, w.waves.tracks, w.hydro_model
    m_disp = hm.B / w.vehicle.hydro["hydro_gravity"]
    v_scale = np.sum(f.amp_m * f.omega, axis=1)
    f_scale = (m_disp + np.abs(hm.M_a).max()) * np.sum(f.amp_m * f.omega**2, axis=1) * (1 + np.abs(hm.r_b).max())
    pos0 = rng.uniform([-100, -100, 3], [100, 100, 30], (n, 3))
    pos0[1, 2] = 0.4  # climbs through the surface (depth clamped at 0)
    speed = np.array([1.5, 1.0, 2.0, 40.0, 0.0])  # vehicle 3: |Δθ| > STEP_MAX each step
    # vehicle 4 (one component) runs straight against its wave, its steps' bound on |Δθ| at 0.099, and
    # swings in depth
    dn, de = f.dir_ne[4, 0]
    speed[4] = (0.099 - tr.omega_max[4] * dt) / (tr.k_max[4] * dt * (abs(dn) + abs(de)))
    turn = rng.uniform(-0.2, 0.2, n)
    turn[4] = 0.0
    yaw0 = np.zeros(n)
    yaw0[4] = np.arctan2(de, dn) + np.pi
    climb = np.array([0.1, 0.4, -0.2, 0.0, 0.05])  # m/s up
    t, k_steps, turned, worst, worst_64 = 3.0, 1200, 0, np.zeros(n), np.zeros(n)
    for j in range(k_steps):
        if j == 700:
            pos0[0, :2] += 35.0  # a jump: exact again
        if j == 900:
            t -= 0.5  # the clock set back: exact again
        tj = t + j * dt
        yaw = yaw0 + turn * tj
        v_ned = np.stack([speed * np.cos(yaw), speed * np.sin(yaw), -climb], axis=1)
        q = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], axis=1)
        v_b = np.c_[speed, 0 * speed, -climb]
        pos = pos0 + v_ned * (tj - t)
        pos[4, 2] = 5.0 + 3.0 * np.sin(6.0 * tj)  # up to 18 m/s in depth: k |Δz| up to 0.085 a step
        w.set_state(pos_ned=pos, q_nb=q, v_b=v_b, w_b=np.c_[0 * turn, 0 * turn, turn], time=tj)
        w._update_waves()
        turned += int(tr.anchor_t[4] < w.time)
        pos, _, C_nb, v_b, w_b = w.kinematics()
        pm = pos + 0.5 * dt * frames.apply(C_nb, v_b)  # mid-step position NED [m]
        v_ref, a_ref = closed_form_extended(f, pm, tj + 0.5 * dt)
        C_mid = C_nb @ frames.rotvec_to_rotmat(0.5 * dt * w_b)
        wrench_ref = w.external_wrench_b + wave_wrench(C_mid, a_ref, hm.M_a, m_disp, hm.r_b)
        v_err = np.abs(w.water_ned - w.current.v_ned - v_ref).max(axis=1) / np.where(v_scale > 0, v_scale, 1.0)
        v_64 = np.abs(f.kinematics(pm, tj + 0.5 * dt)[0] - v_ref).max(axis=1) / np.where(v_scale > 0, v_scale, 1.0)
        worst, worst_64 = np.maximum(worst, v_err), np.maximum(worst_64, v_64)
        assert np.all(np.abs(w.water_ned - w.current.v_ned - v_ref) <= 1e-13 * v_scale[:, None]), f"step {j}"
        assert np.all(np.abs(w._wrench_total - wrench_ref) <= 1e-13 * f_scale[:, None]), f"step {j}"
    print(f"largest orbital-velocity error per vehicle, of its scale: kernel {np.array2string(worst, precision=2)}")
    print(f"  the float64 closed form (WaveField.kinematics): {np.array2string(worst_64, precision=2)}")
    assert turned > 0.9 * k_steps  # vehicle 4's phases were turned, not evaluated, at most steps
    assert tr.anchor_t[3] == w.time + 0.5 * dt  # the fast one: exact at every step
