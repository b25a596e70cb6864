"""DVL beam model: geometry, noise and loss statistics (≥ 1e4 pings), lock, lever arm, bad input.

Statistical bounds: with n independent samples, the relative standard error of a
sample standard deviation is 1/√(2n), of a proportion √(p(1−p)/n); every bound
below is at least 4.5 standard errors (false-failure odds below 1e-5).
"""

import math

import numpy as np
import pytest

from auvsim import frames
from auvsim.dynamics.simulate import run
from auvsim.dynamics.world import World
from auvsim.environment.seabed import SeabedConfig
from auvsim.rng import vehicle_seeds
from auvsim.sensors.common import SensorConfigError
from auvsim.sensors.dvl import DVL, BurstLoss, DVLConfig, Outage, beam_matrix


def cruise(
    n,
    duration,
    config,
    depth=40.0,
    seabed_depth=60.0,
    kind="flat",
    seed=0,
    w_b=(0, 0, 0),
    q_nb=(1, 0, 0, 0),
    vehicle="remus100_fossen",
    dt=0.01,
):
    """n vehicles cruising straight (or spinning at w_b), a DVL on each; returns the DVL record."""
    w = World(vehicle, n=n, dt=dt, seabed=SeabedConfig(kind=kind, depth_m=seabed_depth, size_m=1500, seed=seed))
    w.set_state(pos_ned=[0, 0, depth], q_nb=q_nb, v_b=[1.5, 0.1, 0.05], w_b=w_b, act=[0, 0, 900])
    w.set_controls(0, 0, 900)
    dvl = DVL(config, vehicle_seeds(seed, n))
    run(w, duration, record_every=100, sensors=[dvl])
    return dvl.result(), w


def test_beam_matrix_is_30_degree_janus():
    H = beam_matrix(30.0, (45, 135, 225, 315))
    np.testing.assert_allclose(np.linalg.norm(H, axis=1), 1.0)
    np.testing.assert_allclose(np.degrees(np.arccos(H[:, 2])), 30.0)  # 30° from vertical (down)
    np.testing.assert_allclose(np.degrees(np.arctan2(H[:, 1], H[:, 0])), [45, 135, -135, -45])
    np.testing.assert_allclose(H[0] + H[2], [0, 0, 2 * math.cos(math.radians(30))], atol=1e-15)  # opposite pairs
    s, c = math.sin(math.radians(30)), math.cos(math.radians(30))
    np.testing.assert_allclose(H.T @ H, np.diag([2 * s * s, 2 * s * s, 4 * c * c]), atol=1e-15)


def test_default_noise_gives_0p02_horizontal():
    """≥ 1e4 pings: σ_x = σ_y = 0.02 m/s, σ_z = σ_b/(2 cos 30°), per-beam σ_b = 0.01414 m/s."""
    cfg = DVLConfig(rate_hz=10.0)
    assert cfg.beam_sigma() == pytest.approx(0.02 * math.sqrt(2) * 0.5, rel=1e-12)
    rec, _ = cruise(100, 10.0, cfg)
    err = (rec["velocity_dvl_mps"] - rec["true_velocity_dvl_mps"]).reshape(-1, 3)
    assert len(err) >= 10_000 and rec["bottom_lock"].all()
    n = len(err)
    tol = 4.5 / math.sqrt(2 * n)
    sx, sy, sz = err.std(axis=0)
    print(f"{n} pings: sigma = {sx:.5f}, {sy:.5f}, {sz:.5f} m/s (bounds ±{tol:.1%})")
    assert sx == pytest.approx(0.02, rel=tol) and sy == pytest.approx(0.02, rel=tol)
    assert sz == pytest.approx(cfg.beam_sigma() / (2 * math.cos(math.radians(30))), rel=tol)
    assert np.abs(err.mean(axis=0)).max() < 4.5 * 0.02 / math.sqrt(n)
    # error velocity: noise-only, zero mean, σ_b / cos θ for Janus
    e = rec["error_velocity_mps"].ravel()
    assert e.std() == pytest.approx(cfg.beam_sigma() / math.cos(math.radians(30)), rel=tol)


def test_iid_loss_rate():
    p = 0.2
    rec, _ = cruise(100, 10.0, DVLConfig(rate_hz=10.0, loss_probability=p))
    lost = ~rec["beam_valid"]
    n = lost.size
    assert n >= 40_000
    assert lost.mean() == pytest.approx(p, abs=4.5 * math.sqrt(p * (1 - p) / n))
    # lock needs 3 of 4 beams: P = (1−p)^4 + 4 p (1−p)^3
    p_lock = (1 - p) ** 4 + 4 * p * (1 - p) ** 3
    m = rec["bottom_lock"].size
    assert rec["bottom_lock"].mean() == pytest.approx(p_lock, abs=4.5 * math.sqrt(p_lock * (1 - p_lock) / m))
    # invalid beams are NaN, and velocities are NaN without lock
    assert np.all(np.isnan(rec["beam_velocity_mps"][lost]))
    assert np.all(np.isnan(rec["velocity_dvl_mps"][~rec["bottom_lock"]]))


def test_burst_loss_fraction_and_length():
    b = BurstLoss(p_good_to_bad=0.05, p_bad_to_good=0.25)
    rec, _ = cruise(50, 40.0, DVLConfig(rate_hz=10.0, burst=b))
    lost = ~rec["beam_valid"]  # [pings, vehicles, beams]
    frac = b.p_good_to_bad / (b.p_good_to_bad + b.p_bad_to_good)
    # bursts correlate neighbouring pings: effective samples ≈ n / (1 + 2·0.7/0.3)
    n_eff = lost.size * (1 - 0.7) / (1 + 0.7)
    assert lost.mean() == pytest.approx(frac, abs=4.5 * math.sqrt(frac * (1 - frac) / n_eff))
    runs = []
    for seq in lost.transpose(1, 2, 0).reshape(-1, lost.shape[0]):
        edges = np.diff(np.concatenate([[0], seq.astype(int), [0]]))
        starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
        for s, e in zip(starts, ends):
            if s > 0 and e < len(seq):  # drop runs cut by the ends
                runs.append(e - s)
    runs = np.array(runs)
    mean_len = 1 / b.p_bad_to_good
    sd = math.sqrt(1 - b.p_bad_to_good) / b.p_bad_to_good
    print(f"{len(runs)} bursts, mean length {runs.mean():.3f} pings (expected {mean_len})")
    assert len(runs) > 1000
    assert runs.mean() == pytest.approx(mean_len, abs=4.5 * sd / math.sqrt(len(runs)))


def test_bottom_lock_lost_above_max_range_times_cos30():
    limit = 90.0 * math.cos(math.radians(30))  # 77.94 m
    alts = np.array([limit - 0.5, limit + 0.5])
    w = World("remus100_fossen", n=2, seabed=SeabedConfig(depth_m=200.0, size_m=500))
    w.set_state(pos_ned=np.column_stack([[0, 0], [0, 0], 200.0 - alts]))
    dvl = DVL(DVLConfig(ideal=True), vehicle_seeds(0, 2))
    run(w, 3.0, record_every=100, sensors=[dvl])
    rec = dvl.result()
    np.testing.assert_allclose(rec["altitude_m"][-1], alts, atol=1e-3)
    assert rec["bottom_lock"][:, 0].all() and not rec["bottom_lock"][:, 1].any()
    np.testing.assert_allclose(rec["beam_range_m"][-1, 0], (limit - 0.5) / math.cos(math.radians(30)), rtol=1e-5)


def test_noise_free_dvl_reproduces_truth_and_lever_arm_term():
    """ideal=True switches every error off, even when configured; lever arm adds ω × r."""
    r = np.array([-1.8, 0.2, 0.4])
    cfg = DVLConfig(
        ideal=True,
        lever_arm_m=tuple(r),
        misalignment_rpy_deg=(1, 2, 3),
        scale_factor=0.01,
        bias_mps=0.05,
        latency_s=0.5,
        loss_probability=0.5,
        outlier_probability=0.5,
    )
    q = frames.euler_to_quat(0.1, -0.15, 0.8)
    rec, w = cruise(3, 20.0, cfg, w_b=(0.05, -0.04, 0.1), q_nb=q)
    assert rec["bottom_lock"].all()
    np.testing.assert_allclose(rec["velocity_dvl_mps"], rec["true_velocity_dvl_mps"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rec["time_s"][:, None] + 0 * rec["measured_at_s"], rec["measured_at_s"])
    # the truth recorded at the stamp: v_dvl − v_b = ω × r (zero mounting) — checked via a separate sample
    w2 = World("remus100_fossen", n=1, seabed=SeabedConfig(depth_m=60, size_m=1500))
    w2.set_state(pos_ned=[0, 0, 40], v_b=[1.2, -0.1, 0.05], w_b=[0.1, -0.05, 0.2])
    dvl = DVL(DVLConfig(ideal=True, lever_arm_m=tuple(r)), [0])
    tr = run(w2, 1.0, record_every=1, sensors=[dvl])
    rec = dvl.result()
    k = int(np.argmin(np.abs(tr.time_s - rec["time_s"][0])))
    wb, vb = tr.w_b_radps[k, 0], tr.v_b_mps[k, 0]
    np.testing.assert_allclose(rec["velocity_dvl_mps"][0, 0] - vb, np.cross(wb, r), atol=1e-12)
    assert np.linalg.norm(np.cross(wb, r)) > 0.05


def test_three_beams_give_the_true_velocity_and_two_do_not():
    cfg = DVLConfig(ideal=True, outages=(Outage(2.0, 5.0, (2,)), Outage(6.0, 8.0, (1, 3))))
    rec, _ = cruise(2, 10.0, cfg)
    t = rec["time_s"]
    three = (t >= 2) & (t < 5)
    two = (t >= 6) & (t < 8)
    assert rec["beam_valid"][three].sum(-1).max() == 3 and rec["bottom_lock"][three].all()
    np.testing.assert_allclose(rec["velocity_dvl_mps"][three], rec["true_velocity_dvl_mps"][three], atol=1e-12)
    assert np.isnan(rec["error_velocity_mps"][three]).all()
    assert not rec["bottom_lock"][two].any() and np.isnan(rec["velocity_dvl_mps"][two]).all()
    ok = ~(three | two)
    np.testing.assert_allclose(rec["error_velocity_mps"][ok], 0, atol=1e-12)


def test_complete_outage_and_latency():
    cfg = DVLConfig(latency_s=0.5, outages=(Outage(3.0, 6.0),))
    rec, _ = cruise(2, 10.0, cfg)
    np.testing.assert_allclose(rec["time_s"][:, None] - rec["measured_at_s"], 0.5)
    out = (rec["time_s"] >= 3) & (rec["time_s"] < 6)
    assert out.sum() == 3 and not rec["bottom_lock"][out].any()
    assert rec["bottom_lock"][~out].all()


def test_attitude_and_steep_terrain_lose_beams():
    # at 60° roll (starboard down) the port beams point 7° below horizontal: slant range
    # 40 m / sin 7° ≈ 300 m > 90 m, so only the starboard beams keep the bottom (first ping,
    # before the restoring moment rights the vehicle)
    q = frames.euler_to_quat(math.radians(60), 0, 0)
    rec, _ = cruise(1, 3.0, DVLConfig(ideal=True), q_nb=q, depth=20, seabed_depth=60)
    np.testing.assert_array_equal(rec["beam_valid"][0, 0], [True, True, False, False])  # 45°, 135° starboard
    assert not rec["bottom_lock"][0, 0]
    # steep terrain: beams that land on canyon walls hit them beyond the incidence limit
    lost = {}
    for limit in (30.0, 89.0):
        rec, w = cruise(
            8,
            60.0,
            DVLConfig(ideal=True, max_incidence_deg=limit),
            kind="canyon",
            seed=4,
            depth=20,
            seabed_depth=40,
            vehicle="snapir_a18d",
        )
        lost[limit] = 1 - rec["beam_valid"].mean()
    print(f"canyon (max slope {w.seabed.max_slope_deg():.0f}°): beams lost {lost}")
    assert w.seabed.max_slope_deg() > 45
    assert lost[30.0] > 0.01 and lost[30.0] > 2 * lost[89.0]


def test_compiled_beams_are_mujocos_ray_cast_through_the_bindings():
    """cast_beams (mj_rayHfield called from compiled code) gives the bindings' ranges and, from their
    normals, the same incidence angles, on a canyon's walls and floor, for rays in random directions
    (MuJoCo world frame, z up), some of which miss (upwards, off the grid)."""
    import mujoco

    from auvsim import mujoco_c
    from auvsim.sensors.dvl import cast_beams

    w = World("snapir_a18d", n=1, seabed=SeabedConfig(kind="canyon", depth_m=40.0, size_m=500, seed=4))
    m, d, gid = w.model, w.data, w.seabed_geom
    rng = np.random.default_rng(1)
    origins = np.column_stack([rng.uniform(-300, 300, (200, 2)), rng.uniform(-35, -5, 200)])  # MuJoCo world (z up)
    dirs = rng.standard_normal((200, 4, 3))
    dirs[:, :3, 2] = -np.abs(dirs[:, :3, 2]) - 0.3  # three beams downwards, the fourth any way (some miss)
    dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
    ranges, incid = np.full((200, 4), np.nan), np.full((200, 4), np.nan)
    cast_beams(mujoco_c.address("mj_rayHfield"), m._address, d._address, gid, origins, dirs, ranges, incid)
    want_r, want_i = np.full((200, 4), np.nan), np.full((200, 4), np.nan)
    normal = np.zeros(3)
    for k in range(200):
        for b in range(4):
            dist = mujoco.mj_rayHfield(m, d, gid, origins[k], dirs[k, b], normal)
            if dist >= 0:
                want_r[k, b] = dist
                want_i[k, b] = math.degrees(math.acos(min(1.0, abs(float(normal @ dirs[k, b])))))
    hit = ~np.isnan(want_r)
    assert 0.5 < hit.mean() < 0.95 and (want_i[hit] > 30).any()  # misses, and steep walls among the hits
    np.testing.assert_array_equal(np.isnan(ranges), ~hit)
    np.testing.assert_array_equal(ranges[hit], want_r[hit])
    np.testing.assert_allclose(incid[hit], want_i[hit], rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"horizontal_noise_mps": -0.01}, "dvl.horizontal_noise_mps"),
        ({"loss_probability": 1.5}, "dvl.loss_probability"),
        ({"burst": BurstLoss(p_good_to_bad=-0.1)}, "dvl.burst.p_good_to_bad"),
        ({"beam_azimuths_deg": (0.0, 120.0)}, "dvl.beam_azimuths_deg"),
        ({"outages": (Outage(5.0, 2.0),)}, "dvl.outages[0].end_s"),
        ({"min_range_m": 10.0, "max_range_m": 5.0}, "dvl.max_range_m"),
        ({"bias_mps": (0.1, 0.2)}, "dvl.bias_mps"),
        ({"outages": (Outage(1.0, 2.0, (5,)),)}, "dvl.outages[0].beams"),
    ],
)
def test_bad_config_names_the_field(kwargs, field):
    with pytest.raises(SensorConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
        DVL(DVLConfig(**kwargs), [0])


def test_outage_outside_the_run_is_rejected_before_simulating():
    w = World("remus100_fossen", n=1, seabed=SeabedConfig(depth_m=60, size_m=500))
    dvl = DVL(DVLConfig(outages=(Outage(50.0, 80.0),)), [0])
    with pytest.raises(SensorConfigError, match=r"dvl.outages\[0\]: starts at 50.0 s, after the run ends"):
        run(w, 20.0, sensors=[dvl])
    assert w.time == 0.0  # nothing was simulated


def test_dvl_needs_a_seabed():
    w = World("remus100_fossen", n=1)
    with pytest.raises(SensorConfigError, match="no seabed"):
        run(w, 2.0, sensors=[DVL(DVLConfig(), [0])])


def test_scale_bias_and_misalignment_closed_forms():
    # scale factor only: every beam scales, so does the solution
    rec, _ = cruise(2, 5.0, DVLConfig(beam_noise_mps=0.0, scale_factor=0.01))
    np.testing.assert_allclose(rec["velocity_dvl_mps"], 1.01 * rec["true_velocity_dvl_mps"], atol=1e-12)
    # equal bias on all beams looks like vertical velocity b / cos θ
    rec, _ = cruise(2, 5.0, DVLConfig(beam_noise_mps=0.0, bias_mps=0.01))
    d = rec["velocity_dvl_mps"] - rec["true_velocity_dvl_mps"]
    np.testing.assert_allclose(d, np.broadcast_to([0, 0, 0.01 / math.cos(math.radians(30))], d.shape), atol=1e-12)
    # misalignment: the instrument measures in its true frame; rotating with the nominal
    # mounting leaves an error C_bd,nom v_d − v_b = (R(mis)ᵀ − I) v_b for zero lever arm
    mis = (0.0, 0.0, 2.0)
    rec, _ = cruise(1, 5.0, DVLConfig(beam_noise_mps=0.0, misalignment_rpy_deg=mis))
    from auvsim.frames import rpy_deg_to_rotmat as rotation_rpy

    v_b = rec["v_b_mps"][0, 0]
    np.testing.assert_allclose(rec["velocity_body_mps"][0, 0], rotation_rpy(mis).T @ v_b, atol=1e-12)
    assert np.linalg.norm(rec["velocity_body_mps"][0, 0] - v_b) > 0.03


@pytest.mark.parametrize("latency", [-1.5, 0.7])
def test_signed_latency_measures_the_instant_stamp_minus_latency(latency):
    """stamp = measured_at + latency, either sign. A DVL ahead of its reference (latency < 0, the
    Snapir's −1.5 s) reports at stamp t the velocity of t + 1.5 s; the labels stay at the stamp."""
    w = World("remus100_fossen", n=1, dt=0.01, seabed=SeabedConfig(kind="flat", depth_m=60.0, size_m=1500))
    w.set_state(pos_ned=[0, 0, 30], v_b=[1.5, 0, 0], act=[0, 0, 900])
    w.set_controls(0.2, 0.0, 1200)  # turning and accelerating: the velocity changes every second
    dvl = DVL(DVLConfig(horizontal_noise_mps=0.0, latency_s=latency), vehicle_seeds(0, 1))
    truth = run(w, 10.0, record_every=10, sensors=[dvl])
    rec = dvl.result()
    t = rec["time_s"]
    np.testing.assert_allclose(t[:, None] - rec["measured_at_s"], latency, atol=1e-12)
    assert rec["measured_at_s"].min() >= 0 and rec["measured_at_s"].max() <= 10.0 + 1e-9
    assert len(t) == 10 - int(math.ceil(abs(latency))) + 1  # pings whose measured instant lies in the run
    idx = lambda times: np.round(times / 0.1).astype(int)  # noqa: E731
    v_meas = truth.v_b_mps[idx(rec["measured_at_s"][:, 0]), 0]
    np.testing.assert_allclose(rec["velocity_dvl_mps"][:, 0], v_meas, atol=1e-12)
    np.testing.assert_allclose(rec["v_b_mps"][:, 0], truth.v_b_mps[idx(t), 0], atol=1e-12)
    assert np.abs(v_meas - truth.v_b_mps[idx(t), 0]).max() > 0.01  # the shift is visible


def test_stacked_least_squares_is_lstsq_bit_for_bit():
    """The DVL solves each ping's vehicles together (lstsq_stack); each solution has the bits of
    np.linalg.lstsq on that vehicle alone, for three and four beams and badly conditioned beams."""
    from auvsim.sensors.dvl import beam_matrix, lstsq_stack

    rng = np.random.default_rng(3)
    H = beam_matrix(25.0, [45, 135, 225, 315])
    for m, scale in ((4, 1.0), (3, 1.0), (3, 1e-7), (4, 1e6)):
        A = np.stack([H[np.sort(rng.choice(4, m, replace=False))] for _ in range(200)])
        A[::7] += scale * 1e-9 * rng.normal(size=A[::7].shape)  # some not exactly the beam rows
        b = scale * rng.normal(size=(200, m))
        got = lstsq_stack(A, b)
        want = np.array([np.linalg.lstsq(A[i], b[i], rcond=None)[0] for i in range(200)])
        np.testing.assert_array_equal(got, want)
    assert lstsq_stack(np.zeros((0, 3, 3)), np.zeros((0, 3))).shape == (0, 3)
    nan = np.full((2, 4), np.nan)  # what lstsq does with NaN, it does too
    want = np.array([np.linalg.lstsq(A[i], nan[i], rcond=None)[0] for i in range(2)])
    np.testing.assert_array_equal(lstsq_stack(A[:2], nan), want)


def test_run_refuses_a_sensor_that_is_not_one():
    """dynamics.simulate.run drives sensors.common.Sensor objects only, and says so by name."""
    from auvsim.dynamics.world import World

    with pytest.raises(TypeError, match="not an auvsim.sensors.common.Sensor"):
        run(World("remus100_fossen", n=1), 1.0, sensors=[object()])
