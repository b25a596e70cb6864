"""IMU and depth sensor: noise levels, biases, the at-rest reading, bad input."""

import dataclasses
import math

import numpy as np
import pytest

from auvsim.dynamics.simulate import run
from auvsim.dynamics.world import World
from auvsim.rng import vehicle_seeds
from auvsim.sensors.common import SensorConfigError
from auvsim.sensors.imu import IMU, IMU_PRESETS, MG, DepthSensor, DepthSensorConfig, IMUConfig


def at_rest(n, duration, sensors):
    w = World("remus100_fossen", n=n)
    w.set_state(pos_ned=[0, 0, 10])
    run(w, duration, record_every=1000, sensors=sensors)


def test_noise_free_imu_at_rest_reads_minus_g():
    imu = IMU(IMUConfig(ideal=True), vehicle_seeds(0, 2))
    at_rest(2, 1.0, [imu])
    r = imu.result()
    np.testing.assert_allclose(
        r["specific_force_mps2"], np.broadcast_to([0, 0, -9.81], r["specific_force_mps2"].shape), atol=1e-12
    )
    np.testing.assert_allclose(r["angular_rate_radps"], 0, atol=1e-15)
    assert len(r["time_s"]) == 101  # 100 Hz, both ends


def test_white_noise_levels_match_arw_and_vrw():
    cfg = IMUConfig(
        gyro_arw_deg_rth=0.1,
        accel_vrw_mps_rth=0.05,
        gyro_bias_instability_degph=0,
        gyro_turn_on_bias_degph=0,
        accel_bias_instability_mg=0,
        accel_turn_on_bias_mg=0,
    )
    imu = IMU(cfg, vehicle_seeds(1, 10))
    at_rest(10, 20.0, [imu])
    r = imu.result()
    eg = (r["angular_rate_radps"] - r["true_angular_rate_radps"]).reshape(-1)
    ea = (r["specific_force_mps2"] - r["true_specific_force_mps2"]).reshape(-1)
    n = eg.size
    tol = 4.5 / math.sqrt(2 * n)
    assert n >= 60_000
    assert eg.std() == pytest.approx(0.1 * math.pi / 180 / 60 / math.sqrt(0.01), rel=tol)
    assert ea.std() == pytest.approx(0.05 / 60 / math.sqrt(0.01), rel=tol)


def test_turn_on_bias_is_constant_and_spread_across_units():
    cfg = IMUConfig(
        gyro_arw_deg_rth=0,
        accel_vrw_mps_rth=0,
        gyro_bias_instability_degph=0,
        accel_bias_instability_mg=0,
        accel_turn_on_bias_mg=1.0,
        gyro_turn_on_bias_degph=5.0,
    )
    n = 400
    imu = IMU(cfg, vehicle_seeds(2, n))
    at_rest(n, 1.0, [imu])
    r = imu.result()
    ba = r["specific_force_mps2"] - r["true_specific_force_mps2"]
    assert np.ptp(ba, axis=0).max() < 1e-12  # constant over the run
    tol = 4.5 / math.sqrt(2 * 3 * n)
    assert ba[0].std() == pytest.approx(1.0 * MG, rel=tol)
    bg = r["angular_rate_radps"] - r["true_angular_rate_radps"]
    assert bg[0].std() == pytest.approx(5.0 * math.pi / 180 / 3600, rel=tol)


def test_bias_instability_is_gauss_markov():
    cfg = IMUConfig(
        rate_hz=10.0,
        gyro_arw_deg_rth=0,
        accel_vrw_mps_rth=0,
        gyro_turn_on_bias_degph=0,
        accel_turn_on_bias_mg=0,
        accel_bias_instability_mg=0.1,
        bias_correlation_s=5.0,
    )
    imu = IMU(cfg, vehicle_seeds(3, 50))
    at_rest(50, 200.0, [imu])
    r = imu.result()
    b = r["specific_force_mps2"] - r["true_specific_force_mps2"]
    # 2001 samples x 150 series, correlation 50 samples: ~ 6000 effective samples
    assert b.std() == pytest.approx(0.1 * MG, rel=0.06)
    x = b.reshape(b.shape[0], -1)
    rho = (x[1:] * x[:-1]).mean() / (x * x).mean()
    assert rho == pytest.approx(math.exp(-0.1 / 5.0), abs=0.01)


def test_presets_are_ordered_by_grade():
    g = [IMU_PRESETS[k] for k in ("navigation_fog", "tactical", "consumer_mems")]
    for f in ("gyro_arw_deg_rth", "gyro_bias_instability_degph", "accel_turn_on_bias_mg"):
        vals = [getattr(c, f) for c in g]
        assert vals == sorted(vals) and vals[0] < vals[-1]


def test_depth_sensor_noise_and_bias():
    dep = DepthSensor(DepthSensorConfig(rate_hz=10.0, noise_m=0.05, bias_m=0.2), vehicle_seeds(4, 20))
    at_rest(20, 100.0, [dep])
    r = dep.result()
    e = r["depth_m"] - r["true_depth_m"]
    n = e.size
    assert e.std() == pytest.approx(0.05, rel=4.5 / math.sqrt(2 * n))
    assert e.mean() == pytest.approx(0.2, abs=4.5 * 0.05 / math.sqrt(n))
    np.testing.assert_allclose(r["true_depth_m"], 10.0, atol=1e-9)


@pytest.mark.parametrize(
    "make,field",
    [
        (lambda: IMU(IMUConfig(gyro_arw_deg_rth=-1), [0]), "imu.gyro_arw_deg_rth"),
        (lambda: IMU(IMUConfig(rate_hz=0), [0]), "imu.rate_hz"),
        (lambda: DepthSensor(DepthSensorConfig(noise_m=-0.1), [0]), "depth.noise_m"),
    ],
)
def test_bad_config_names_the_field(make, field):
    with pytest.raises(SensorConfigError, match=field):
        make()


def test_rate_must_divide_the_simulation_step():
    w = World("remus100_fossen", n=1)
    with pytest.raises(SensorConfigError, match="imu.rate_hz"):
        run(w, 1.0, sensors=[IMU(IMUConfig(rate_hz=30.0), [0])])


def test_lever_arm_specific_force_closed_form():
    """An ideal IMU at r from CO on a body turning at constant ω (no translation): the specific force is
    the centripetal ω × (ω × r) minus gravity along body down, by hand for ω = [0, 0, 0.5] rad/s, r = [2, 0, 0] m:
    ω × (ω × r) = [−0.5, 0, 0] m/s², so f = [−0.5, 0, −g] with the body level."""
    from types import SimpleNamespace

    imu = IMU(IMUConfig(ideal=True, lever_arm_m=(2.0, 0.0, 0.0)), seeds=[0, 1], gravity=9.81)
    C = np.broadcast_to(np.eye(3), (2, 3, 3))
    for k in range(3):
        ev = SimpleNamespace(
            time_s=0.01 * k, nu_dot=np.zeros((2, 6)), v_b=np.zeros((2, 3)), w_b=np.tile([0.0, 0.0, 0.5], (2, 1)), C_nb=C
        )
        imu.sample(k, None, ev, None, None)
    f = imu.result()["specific_force_mps2"]
    assert f.shape == (3, 2, 3)
    np.testing.assert_allclose(f, np.broadcast_to([-0.5, 0.0, -9.81], (3, 2, 3)), atol=1e-12)


def test_increments_match_an_independent_computation_from_the_truth():
    """A vehicle turning and pitching, IMU at r = (0.5, 0.2, 0.1): Δθ_k is the rotation vector of
    C_nb(k−1)ᵀ C_nb(k) and Δv_k = C_nb(k−1)ᵀ (v_k − v_k−1 − g h) of the IMU point, v = C_nb (v_b + ω × r),
    here computed with scipy's rotations from the recorded truth (another code path)."""
    from scipy.spatial.transform import Rotation

    r, h = np.array([0.5, 0.2, 0.1]), 0.01
    world = World("remus100_fossen", n=1)
    world.set_state(pos_ned=[0, 0, 10], v_b=[1.5, 0, 0], w_b=[0.05, 0.02, 0.2], act=[0.2, 0.1, 1000.0])
    imu = IMU(IMUConfig(ideal=True, increments=True, lever_arm_m=tuple(r)), vehicle_seeds(0, 1))
    tr = run(world, 3.0, record_every=1, sensors=[imu])
    res = imu.result()
    assert len(res["time_s"]) == len(tr.time_s) == 301
    rot = Rotation.from_quat(tr.q_nb[:, 0][:, [1, 2, 3, 0]])
    dth = (rot[:-1].inv() * rot[1:]).as_rotvec()
    v_imu = rot.apply(tr.v_b_mps[:, 0] + np.cross(tr.w_b_radps[:, 0], r))
    dv = rot[:-1].inv().apply(v_imu[1:] - v_imu[:-1] - np.array([0, 0, 9.81]) * h)
    assert np.abs(dth).max() > 1e-3  # it does turn
    assert np.isnan(res["delta_angle_rad"][0]).all() and np.isnan(res["delta_velocity_mps"][0]).all()
    np.testing.assert_allclose(res["delta_angle_rad"][1:, 0], dth, atol=1e-13)
    np.testing.assert_allclose(res["delta_velocity_mps"][1:, 0], dv, atol=1e-12)


def test_increments_carry_the_rate_and_force_errors_times_the_interval():
    cfg = IMUConfig(gyro_arw_deg_rth=0.1, accel_vrw_mps_rth=0.05, increments=True)
    ideal = IMU(dataclasses.replace(cfg, ideal=True), vehicle_seeds(3, 2))
    noisy = IMU(cfg, vehicle_seeds(3, 2))
    at_rest(2, 1.0, [ideal, noisy])
    a, b = ideal.result(), noisy.result()
    err_w = b["angular_rate_radps"] - b["true_angular_rate_radps"]
    np.testing.assert_allclose(b["delta_angle_rad"][1:] - a["delta_angle_rad"][1:], err_w[:-1] * 0.01, atol=1e-15)
    assert "delta_angle_rad" not in IMU(IMUConfig(ideal=True), vehicle_seeds(3, 1)).result()


def test_first_order_filter_is_lfilter_bit_for_bit():
    """The IMU's bias recursion gives scipy.signal.lfilter's numbers exactly (it replaced it)."""
    from scipy.signal import lfilter

    from auvsim.sensors.imu import first_order_filter

    rng = np.random.default_rng(7)
    for phi in (0.999, 0.5, np.exp(-0.01 / 300.0)):
        u = rng.normal(size=(20000, 8, 3)) * rng.uniform(1e-6, 1.0)
        zi = rng.normal(size=(8, 3))
        want = lfilter([1.0], [1.0, -phi], u, axis=0, zi=(phi * zi)[None])[0]
        got = first_order_filter(u, phi * zi, -phi)
        np.testing.assert_array_equal(got, want)
    # and it can fail: one rounding more in the recursion is seen
    assert not np.array_equal(first_order_filter(u, phi * zi, -phi * (1 + 2**-52)), want)
