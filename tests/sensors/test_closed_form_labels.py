"""Sensors and labels against closed forms, so that each error term has a test of its own:
the depth sensor's lever arm under attitude, the DVL group's inertial-acceleration label
(ω × v included) against an independent differentiation of the truth, and the wave fluid
acceleration resolved in the body frame."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from auvsim import frames
from auvsim.data import generate as datagen
from auvsim.data.config import load_preset
from auvsim.data.reader import open_dataset
from auvsim.environment.waves import wave_wrench
from auvsim.sensors.imu import DepthSensor, DepthSensorConfig


def test_depth_of_a_sensor_off_the_origin_under_roll_and_pitch():
    """z_sensor = z_CO + (C_nb r)_z; the third row of C_nb (ZYX) is [−sin θ, cos θ sin φ, cos θ cos φ], so
    for r = (2, 0.3, 0.5) m: z = z_CO − 2 sin θ + 0.3 cos θ sin φ + 0.5 cos θ cos φ, whatever the heading."""
    r = (2.0, 0.3, 0.5)
    dep = DepthSensor(DepthSensorConfig(ideal=True, lever_arm_m=r), [0, 1, 2])
    roll, pitch, yaw = np.array([0.0, 0.3, -0.2]), np.array([0.0, 0.25, -0.4]), np.array([0.0, 1.0, 2.5])
    pos = np.array([[0.0, 0.0, 10.0], [5.0, 1.0, 20.0], [0.0, -3.0, 7.5]])
    C = frames.euler_to_rotmat(roll, pitch, yaw)
    for k in range(2):
        dep.sample(k, None, SimpleNamespace(time_s=0.1 * k, C_nb=C), pos, None)
    z = dep.result()["true_depth_m"]
    expected = (
        pos[:, 2] - r[0] * np.sin(pitch) + r[1] * np.cos(pitch) * np.sin(roll) + r[2] * np.cos(pitch) * np.cos(roll)
    )
    np.testing.assert_allclose(z, np.broadcast_to(expected, (2, 3)), rtol=0, atol=1e-12)
    assert abs(expected[2] - (pos[2, 2] + r[2])) > 0.5  # the attitude matters by more than the noise


@pytest.fixture(scope="module")
def turning(tmp_path_factory):
    """One 80 s quick-preset trajectory (turns and depth changes), truth at 100 Hz."""
    p = tmp_path_factory.mktemp("labels") / "turning.h5"
    cfg = load_preset("quick")
    cfg["dataset"].update(trajectories=1, duration_s=80.0, batch_size=1, split={"train": 1.0, "val": 0.0, "test": 0.0})
    datagen.generate(cfg, p, progress=False)
    with open_dataset(p) as ds:
        return ds.load(ds.trajectories()[0], groups=("truth", "dvl"))


def test_inertial_acceleration_label_is_the_derivative_of_the_ned_velocity(turning):
    """dvl/a_inertial_b_mps2 = C_nbᵀ d(v_NED)/dt at each stamp, against numpy.gradient of the 100 Hz
    truth's C_nb v_b (error O(dt²): below 2e-3 m/s² here), where ω × v reaches several times that."""
    tr, dv = turning["truth"], turning["dvl"]
    C = frames.quat_to_rotmat(tr["q_nb"])
    a_ned = np.gradient(frames.apply(C, tr["v_b_mps"]), tr["time_s"], axis=0)
    idx = np.searchsorted(tr["time_s"], dv["time_s"] - 1e-9)
    inner = (idx > 0) & (idx < len(tr["time_s"]) - 1)
    assert np.abs(tr["time_s"][idx] - dv["time_s"]).max() < 1e-9
    expected = frames.apply_T(C[idx[inner]], a_ned[idx[inner]])
    np.testing.assert_allclose(dv["a_inertial_b_mps2"][inner], expected, rtol=0, atol=2e-3)
    np.testing.assert_allclose(tr["a_inertial_b_mps2"][idx[inner]], expected, rtol=0, atol=2e-3)
    coriolis = np.cross(tr["w_b_radps"][idx[inner]], tr["v_b_mps"][idx[inner]])
    assert np.abs(coriolis).max() > 0.02  # the ω × v term is well above the tolerance
    # and the other label is the derivative of the body velocity itself
    vdot = np.gradient(tr["v_b_mps"], tr["time_s"], axis=0)[idx[inner]]
    np.testing.assert_allclose(dv["vdot_b_mps2"][inner], vdot, rtol=0, atol=2e-3)


def test_wave_acceleration_is_resolved_in_the_body_frame():
    """A northward fluid acceleration of 1 m/s² seen by a vehicle heading east (ψ = 90°) pitched 20° up:
    in body FRD it is C_nbᵀ [1, 0, 0] = [0, −1, 0] rotated by the pitch about y: [0, −1, 0] (the pitch
    does not move the y axis) — and for heading north pitched up, [cos θ, 0, sin θ]. Froude–Krylov force
    = displaced mass × that, plus M_A's first three columns times it."""
    M_a = np.diag([10.0, 200.0, 220.0, 5.0, 60.0, 70.0])
    m = 1000.0
    theta = math.radians(20.0)
    cases = [
        ((0.0, theta, math.pi / 2), [0.0, -1.0, 0.0]),
        ((0.0, theta, 0.0), [math.cos(theta), 0.0, math.sin(theta)]),
    ]
    for (roll, pitch, yaw), a_b in cases:
        C = frames.euler_to_rotmat(np.array([roll]), np.array([pitch]), np.array([yaw]))
        w = wave_wrench(C, np.array([[1.0, 0.0, 0.0]]), M_a, m, (0.0, 0.0, 0.0))[0]
        np.testing.assert_allclose(w[:3], (m + np.diag(M_a)[:3]) * np.asarray(a_b), rtol=0, atol=1e-9)
        np.testing.assert_allclose(w[3:], 0.0, atol=1e-9)
