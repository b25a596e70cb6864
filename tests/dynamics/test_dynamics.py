"""The MuJoCo world moves with the exact Fossen dynamics: added mass, batching, divergence."""

import numpy as np
import pytest

from auvsim import frames
from auvsim.dynamics.world import SimulationDiverged, World
from auvsim.environment.current import CurrentConfig
from auvsim.rng import vehicle_seeds
from tests.dynamics.test_hydrodynamics import fossen_gvect


@pytest.mark.parametrize("name", ["remus100_fossen", "snapir_a18d"])
def test_initial_acceleration_includes_added_mass_exactly(name):
    """From rest, MuJoCo's own qacc equals (M_RB + M_A)⁻¹ (τ − g(η)) to 1e-9 relative."""
    rng = np.random.default_rng(0)
    attitudes = np.deg2rad([[0, 0, 0], [20, 0, 0], [0, -30, 45], [10, 25, -120], [-40, 60, 170]])
    n = len(attitudes)
    w = World(name, n=n)
    q = frames.euler_to_quat(*attitudes.T)
    w.set_state(pos_ned=[0, 0, 20], q_nb=q)
    tau = rng.normal(size=(n, 6)) * [50, 50, 50, 5, 5, 5]
    w.external_wrench_b[:] = tau
    w.evaluate()
    got = w.mujoco_nu_dot()
    v = w.vehicle
    M = v.M_rb + v.M_a
    for i, (phi, theta, _psi) in enumerate(attitudes):
        g = fossen_gvect(v.weight_n, v.hydro["hydro_buoyancy"], theta, phi, v.r_cg_frd_m, v.hydro["hydro_r_cb"])
        expected = np.linalg.solve(M, tau[i] - g)
        np.testing.assert_allclose(got[i], expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_remus_sway_force_accelerates_with_added_mass():
    """A sway force F accelerates REMUS at about F/(m + 29.44 kg), not F/m."""
    w = World("remus100_fossen", n=1)
    w.external_wrench_b[0, 1] = 10.0
    w.evaluate()
    v_dot = w.mujoco_nu_dot()[0, 1]
    m = w.vehicle.mass_kg
    # The CG 2 cm below CO couples sway to roll (M_RB[1,3] = −m z_g), which makes the
    # exact value 4.2 % larger than the uncoupled F/(m + 29.44); it is checked to 1e-9
    # against (M_RB + M_A)⁻¹ τ above. Here: near F/(m + 29.44), far from F/m.
    assert v_dot == pytest.approx(10.0 / (m + 29.437636615737272), rel=0.05)
    assert abs(v_dot - 10.0 / m) > 0.3 * 10.0 / m


def _spread_states(n, seed):
    rng = np.random.default_rng(seed)
    q = frames.euler_to_quat(rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n), rng.uniform(-3, 3, n))
    v_b = np.column_stack([rng.uniform(0.5, 2.0, n), rng.normal(0, 0.1, n), rng.normal(0, 0.1, n)])
    w_b = rng.normal(0, 0.05, (n, 3))
    ctrl = np.column_stack([rng.uniform(-0.25, 0.25, n), rng.uniform(-0.25, 0.25, n), rng.uniform(300, 1500, n)])
    pos = rng.normal(0, 50, (n, 3)) + [0, 0, 50]
    currents = [
        CurrentConfig(speed_mps=float(s), direction_deg=float(d), sigma_mps=0.05, tau_s=100.0)
        for s, d in zip(rng.uniform(0, 0.5, n), rng.uniform(0, 360, n))
    ]
    return pos, q, v_b, w_b, ctrl, currents


def test_vehicle_alone_equals_vehicle_in_batch_of_64():
    n, k = 64, 37
    pos, q, v_b, w_b, ctrl, currents = _spread_states(n, 3)
    seeds = vehicle_seeds(11, n)  # Gauss–Markov currents, one stream per vehicle
    batch = World("remus100_fossen", n=n, currents=currents, current_seed=seeds)
    batch.set_state(pos, q, v_b, w_b)
    batch.set_controls(*ctrl.T)
    alone = World("remus100_fossen", n=1, currents=currents[k], current_seed=[seeds[k]])
    alone.set_state(pos[k : k + 1], q[k : k + 1], v_b[k : k + 1], w_b[k : k + 1])
    alone.set_controls(*ctrl[k])
    for _ in range(30):  # 30 s, changing controls every second
        batch.step(100)
        alone.step(100)
        ctrl[:, 0] *= -1
        batch.set_controls(*ctrl.T)
        alone.set_controls(*ctrl[k])
    pb = batch.kinematics()
    pa = alone.kinematics()
    for xb, xa in zip(pb, pa):
        np.testing.assert_allclose(xb[k], xa[0], rtol=0, atol=1e-12)


def test_divergence_names_vehicle_time_and_state():
    w = World("remus100_fossen", n=4)
    w.external_wrench_b[2, 0] = 1e6  # an absurd thrust on vehicle 2
    with pytest.raises(SimulationDiverged, match=r"vehicle 2 diverged at t = \d+\.\d+ s: pos_ned"):
        w.step(2000)
    w = World("remus100_fossen", n=3)
    w.external_wrench_b[1, 3] = np.nan
    with pytest.raises(SimulationDiverged, match="vehicle 1 diverged"):
        w.step(5)


def test_vehicle_without_thrust_drifts_with_the_current():
    """Water-relative hydrodynamics: an unpowered vehicle ends up moving with the water."""
    cur = CurrentConfig(speed_mps=0.4, direction_deg=30.0)
    w = World("remus100_fossen", n=1, currents=cur)
    w.set_state(pos_ned=[0, 0, 10])
    w.step(30000)  # 300 s
    pos, _q, C, v_b, _w = w.kinematics()
    v_ned = C[0] @ v_b[0]
    expected = 0.4 * np.array([np.cos(np.deg2rad(30)), np.sin(np.deg2rad(30)), 0])
    np.testing.assert_allclose(v_ned, expected, atol=2e-3)


def test_bad_world_arguments():
    with pytest.raises(ValueError, match="n >= 1"):
        World("remus100_fossen", n=0)
    with pytest.raises(ValueError, match="dt"):
        World("remus100_fossen", dt=-0.01)
    with pytest.raises(ValueError, match="integrator"):
        World("remus100_fossen", integrator="Verlet")
    with pytest.raises(ValueError, match="current.speed_mps"):
        CurrentConfig(speed_mps=-1)
