"""Ground truth: accelerations come from the dynamics and agree with differentiated motion."""

import numpy as np
import pytest

from auvsim import frames
from auvsim.dynamics.simulate import run
from auvsim.dynamics.truth import FIELDS, TruthRecorder
from auvsim.dynamics.world import World
from auvsim.environment.current import CurrentConfig
from auvsim.frames_jit import point_specific_force
from auvsim.guidance.fleet import MissionController
from auvsim.guidance.maneuvers import random_mission


@pytest.fixture(scope="module")
def truth():
    missions = [random_mission(s, 120, segment_s=(20, 40)) for s in range(3)]
    w = World("remus100_fossen", n=3, currents=CurrentConfig(speed_mps=0.2, direction_deg=40, sigma_mps=0.02, tau_s=60))
    MissionController.initial_state(w, missions)
    return run(w, 120.0, MissionController(w, missions, 0.1), control_every=10, record_every=1)


def test_rate_and_fields(truth):
    assert np.allclose(np.diff(truth.time_s), 0.01)  # 100 Hz
    for name, (shape, unit, frame, _d) in FIELDS.items():
        assert getattr(truth, name).shape == (len(truth.time_s), 3) + shape
        assert unit and frame


def test_body_acceleration_matches_differentiated_velocity(truth):
    """vdot_b from the dynamics vs central differences of v_b (error O(dt²))."""
    t, v, a = truth.time_s, truth.v_b_mps, truth.vdot_b_mps2
    fd = (v[2:] - v[:-2]) / (t[2:] - t[:-2])[:, None, None]
    err = np.abs(fd - a[1:-1])
    # the autopilot changes fin commands every 0.1 s; away from those kinks FD is O(dt²)
    print(f"vdot_b: rms {np.sqrt((a**2).mean()):.3e}, max |FD − dynamics| {err.max():.2e} m/s^2")
    assert np.percentile(err, 99) < 2e-3
    assert np.sqrt((a**2).mean()) > 0.01  # the missions do accelerate


def test_inertial_acceleration_is_derivative_of_ned_velocity(truth):
    t, C = truth.time_s, frames.quat_to_rotmat(truth.q_nb)
    v_ned = np.einsum("knij,knj->kni", C, truth.v_b_mps)
    fd = (v_ned[2:] - v_ned[:-2]) / (t[2:] - t[:-2])[:, None, None]
    fd_b = np.einsum("knji,knj->kni", C[1:-1], fd)
    err = np.abs(fd_b - truth.a_inertial_b_mps2[1:-1])
    assert np.percentile(err, 99) < 2e-3
    # and it differs from vdot_b by ω × v (large in turns)
    diff = truth.a_inertial_b_mps2 - truth.vdot_b_mps2
    np.testing.assert_allclose(diff, np.cross(truth.w_b_radps, truth.v_b_mps), atol=1e-12)


def test_specific_force_at_rest_is_minus_g():
    w = World("remus100_fossen", n=2)
    w.set_state(pos_ned=[0, 0, 5])
    tr = run(w, 1.0)
    np.testing.assert_allclose(tr.specific_force_b_mps2[-1], [[0, 0, -9.81]] * 2, atol=1e-12)


def test_water_velocity_is_ground_minus_current(truth):
    C = frames.quat_to_rotmat(truth.q_nb)
    cur_b = np.einsum("knji,knj->kni", C, truth.current_ned_mps)
    np.testing.assert_allclose(truth.v_water_b_mps, truth.v_b_mps - cur_b, atol=1e-12)


def _filled_recorder(seed: int, k: int, n: int = 4) -> TruthRecorder:
    rng = np.random.default_rng(seed)
    rec = TruthRecorder(k + 7, n, 9.81)
    rec.time_s[:k] = np.arange(k) * 0.01
    for name, arr in rec.raw.items():
        arr[:k] = rng.normal(size=arr[:k].shape)
    rec.raw["q_nb"][:k] /= np.linalg.norm(rec.raw["q_nb"][:k], axis=-1, keepdims=True) * 1.0001  # not unit
    rec.filled(k)
    return rec


def test_compiled_derived_fields_are_bit_identical_to_numpy():
    """TruthRecorder.result (frames_jit.truth_derived) against result_numpy, over two blocks."""
    k = TruthRecorder.BLOCK + 300
    a, b = _filled_recorder(5, k).result(), _filled_recorder(5, k).result_numpy()
    np.testing.assert_array_equal(a.time_s, b.time_s)
    assert a.arrays.keys() == b.arrays.keys() == FIELDS.keys()
    for name in FIELDS:
        np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=name)
    assert np.abs(a.specific_force_b_mps2).max() > 1.0


def test_compiled_point_specific_force_is_bit_identical_to_numpy():
    rng = np.random.default_rng(8)
    nu_dot, v, w, down = rng.normal(size=(50, 3, 6)), *rng.normal(size=(3, 50, 3, 3))
    r = np.array([0.4, -0.1, 0.25])
    out = np.empty((50, 3, 3))
    point_specific_force(nu_dot, v, w, down, r, 9.81, out)
    rb = np.broadcast_to(r, w.shape)
    acc = (
        nu_dot[..., :3] + frames.cross(w, v) + frames.cross(nu_dot[..., 3:], rb) + frames.cross(w, frames.cross(w, rb))
    )
    np.testing.assert_array_equal(out, acc - 9.81 * down)
