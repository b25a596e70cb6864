"""MuJoCo integration against scipy's solve_ivp (DOP853, rtol 1e-10) on a 120 s maneuvering run."""

import numpy as np

from auvsim import frames
from auvsim.dynamics.reference import integrate_reference
from auvsim.dynamics.world import World
from auvsim.environment.current import CurrentConfig

# Tolerances after 120 s (≈ 250 m travelled), MuJoCo RK4 at dt = 0.01 s. Measured
# on the reference machine: position 2.7e-6 m, velocity 2.3e-9 m/s, rate 7e-11 rad/s.
POS_TOL_M, VEL_TOL_MPS, RATE_TOL_RADPS, QUAT_TOL = 1e-4, 1e-7, 1e-8, 1e-7


def test_mujoco_matches_solve_ivp_over_120_s_with_current_and_moving_fins():
    dt = 0.01
    cur = CurrentConfig(speed_mps=0.3, direction_deg=60)
    w = World("remus100_fossen", n=1, dt=dt, currents=cur)
    knots = np.arange(0, 121, 10.0)
    rng = np.random.default_rng(1)
    cmds = np.column_stack([rng.uniform(-0.3, 0.3, 12), rng.uniform(-0.3, 0.3, 12), rng.uniform(800, 1600, 12)])
    q0 = frames.euler_to_quat(0.05, -0.1, 0.7)
    w.set_state(pos_ned=[0, 0, 10], q_nb=q0, v_b=[1.0, 0, 0], act=[0, 0, 1000])
    samples = [np.concatenate(w.kinematics()[0:2] + (w.kinematics()[3], w.kinematics()[4]), axis=1)[0]]
    for k in range(12):
        w.set_controls(*cmds[k])
        w.step(1000)
        p, q, _C, v, wb = w.kinematics()
        samples.append(np.concatenate([p[0], q[0], v[0], wb[0]]))
    mj = np.array(samples)
    y0 = np.concatenate([[0, 0, 10], q0, [1, 0, 0], [0, 0, 0], [0, 0, 1000]])
    _t, ref = integrate_reference(w.vehicle, knots, cmds, y0, current_ned=w.current.v_ned[0])
    err_pos = np.abs(mj[:, :3] - ref[:, :3]).max()
    err_q = np.abs(mj[:, 3:7] - ref[:, 3:7]).max()
    err_v = np.abs(mj[:, 7:10] - ref[:, 7:10]).max()
    err_w = np.abs(mj[:, 10:13] - ref[:, 10:13]).max()
    print(f"max |error| over 120 s: pos {err_pos:.2e} m, quat {err_q:.2e}, vel {err_v:.2e} m/s, rate {err_w:.2e} rad/s")
    assert (
        np.hypot(ref[:, 0], ref[:, 1]).max() > 100
        and np.ptp(np.rad2deg(frames.rotmat_to_euler(frames.quat_to_rotmat(ref[:, 3:7]))[:, 2])) > 60
    ), "the run must actually maneuver"
    assert err_pos < POS_TOL_M
    assert err_q < QUAT_TOL
    assert err_v < VEL_TOL_MPS
    assert err_w < RATE_TOL_RADPS
    np.testing.assert_allclose(w.actuator_states[0], ref[-1, 13:], atol=1e-8)
