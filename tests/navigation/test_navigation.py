"""INS/DVL EKF: mechanisation against the simulated truth, NEES consistency, outage bridging, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.stats import chi2

from auvsim import frames
from auvsim.cli import main as auvsim
from auvsim.data import generate as datagen
from auvsim.data.config import ConfigError, load_preset
from auvsim.data.reader import open_dataset
from auvsim.navigation.filter import NavigationError, mechanise, run_filter
from auvsim.navigation.tuning import nav_config


def _generate(path, n, duration, seed=0, imu=None, ideal=False, maneuvers=None):
    cfg = load_preset("quick")
    cfg["dataset"].update(trajectories=n, duration_s=duration, batch_size=n, seed=seed)
    if maneuvers:
        cfg["mission"]["maneuvers"] = list(maneuvers)
    if imu:
        cfg["imu"] = {"preset": imu}
    if ideal:
        cfg["imu"] = {"ideal": True, "increments": True}
        cfg["dvl"] = {"ideal": True}
    datagen.generate(cfg, path, progress=False)
    return path


@pytest.fixture(scope="module")
def ideal(tmp_path_factory):
    return _generate(tmp_path_factory.mktemp("nav") / "ideal.h5", 2, 100.0, ideal=True)


def _v_ned(tr):
    return frames.apply(frames.quat_to_rotmat(tr["q_nb"]), tr["v_b_mps"])


def _mechanise_samples(mech, imu, tr):
    """Strapdown solution (P, V, C) from the IMU's rate and specific-force samples, started at the
    truth's first state (NED position, velocity, attitude)."""
    C0 = frames.quat_to_rotmat(tr["q_nb"][0])
    return mech(
        imu["time_s"],
        imu["specific_force_mps2"],
        imu["angular_rate_radps"],
        tr["pos_ned_m"][0],
        C0 @ tr["v_b_mps"][0],
        C0,
        gravity=9.81,
    )


def test_mechanisation_with_a_perfect_imu_follows_the_truth(ideal):
    """Perfect IMU, no filter: the strapdown solution against the simulated truth over 100 s.
    Measured 2.1 and 1.9 mm from the 100 Hz samples (benchmarks/navigation_checks.py): the samples of
    piecewise-smooth dynamics fix each interval's rotation to about 3e-10 rad, the attitude drifts
    0.06-0.07 µrad, and a tilt of 1e-7 rad alone gives g t²/2 · 1e-7 = 5 mm after 100 s. The IMU's
    increments do better (next test)."""
    with open_dataset(ideal) as ds:
        for tid in ds.trajectories():
            d = ds.load(tid)
            tr = d["truth"]
            P, V, _ = _mechanise_samples(mechanise, d["imu"], tr)
            assert np.abs(P - tr["pos_ned_m"]).max() < 5e-3, tid
            assert np.abs(V - _v_ned(tr)).max() < 2e-4, tid


def test_mechanisation_of_perfect_increments_reproduces_the_truth_to_a_millimetre(ideal):
    """Issue 16's must-hold: with a perfect IMU that outputs increments (Δθ, Δv over each interval, as
    strapdown IMUs do) the mechanisation follows the simulated truth to 1e-3 m over 100 s (measured
    4.6 and 2.4 µm); from the 100 Hz samples alone it cannot (test above)."""
    with open_dataset(ideal) as ds:
        for tid in ds.trajectories():
            d = ds.load(tid)
            imu, tr = d["imu"], d["truth"]
            C0 = frames.quat_to_rotmat(tr["q_nb"][0])
            args = (imu["time_s"], None, None, tr["pos_ned_m"][0], C0 @ tr["v_b_mps"][0], C0, 9.81)
            P, V, _ = mechanise(*args, dtheta=imu["delta_angle_rad"], dv=imu["delta_velocity_mps"])
            assert tr["time_s"][-1] >= 99.99
            assert np.abs(P - tr["pos_ned_m"]).max() < 1e-3, tid
            assert np.abs(V - _v_ned(tr)).max() < 1e-9, tid


def test_the_fourth_order_rotation_rule_is_what_makes_it_accurate(ideal, monkeypatch):
    """Without the look-ahead samples (the plain trapezoid) the same run drifts 30 times more."""
    import auvsim.navigation.filter as nav

    monkeypatch.setattr(nav, "ROTATION_RULE", "trapezoid")
    with open_dataset(ideal) as ds:
        d = ds.load("000000")
    tr = d["truth"]
    P, _, _ = _mechanise_samples(nav.mechanise, d["imu"], tr)
    assert np.abs(P - tr["pos_ned_m"]).max() > 0.03


def test_filter_is_consistent_over_monte_carlo_runs(tmp_path):
    """NEES of position and of velocity (full 3x3 blocks), averaged over M = 12 runs, inside the
    95 % χ²(3M)/M bounds at four times."""
    p = _generate(tmp_path / "mc.h5", 12, 100.0, seed=3)
    nees_p, nees_v = [], []
    with open_dataset(p) as ds:
        nc = nav_config(ds.settings)
        for tid in ds.trajectories():
            d = ds.load(tid)
            tr = d["truth"]
            r = run_filter(d, nc)
            ks = np.searchsorted(r["time_s"], [20.0, 50.0, 80.0, 99.0])
            ep, ev = r["pos_ned_m"][ks] - tr["pos_ned_m"][ks], r["vel_ned_mps"][ks] - _v_ned(tr)[ks]
            B = r["P_pos_vel"][ks]
            nees_p.append(np.einsum("ka,kab,kb->k", ep, np.linalg.inv(B[:, :3, :3]), ep))
            nees_v.append(np.einsum("ka,kab,kb->k", ev, np.linalg.inv(B[:, 3:, 3:]), ev))
    M = len(nees_p)
    lo, hi = chi2.ppf(0.025, 3 * M) / M, chi2.ppf(0.975, 3 * M) / M
    for name, x in (("position", np.mean(nees_p, axis=0)), ("velocity", np.mean(nees_v, axis=0))):
        assert np.all((x > lo) & (x < hi)), (name, x, lo, hi)


def test_bridging_with_the_true_acceleration_beats_ins_only(tmp_path):
    p = _generate(tmp_path / "b.h5", 1, 260.0, imu="tactical")
    with open_dataset(p) as ds:
        nc, d = nav_config(ds.settings), ds.load("000000")
    tr = d["truth"]
    for L in (5.0, 30.0, 120.0):
        out = (120.0, 120.0 + L)
        errs = {}
        for mode, lab in (("ins_only", None), ("bridge", d["dvl"]["vdot_b_mps2"])):
            r = run_filter(d, nc, outage=out, mode=mode, label_truth=lab, stop_s=out[1] - 0.05)
            e = r["pos_ned_m"][-1] - tr["pos_ned_m"][np.searchsorted(tr["time_s"], r["time_s"][-1])]
            errs[mode] = float(np.hypot(e[0], e[1]))
        assert errs["bridge"] < errs["ins_only"], (L, errs)


def test_bad_input_is_named(ideal):
    with open_dataset(ideal) as ds:
        nc, d = nav_config(ds.settings), ds.load("000000")
    with pytest.raises(NavigationError, match="no imu group"):
        run_filter({"dvl": d["dvl"], "truth": d["truth"]}, nc)
    with pytest.raises(NavigationError, match=r"outage \[50, 500\] s is not inside the run"):
        run_filter(d, nc, outage=(50.0, 500.0))
    with pytest.raises(NavigationError, match="mode 'coast'"):
        run_filter(d, nc, mode="coast")
    with pytest.raises(NavigationError, match="needs an estimator"):
        run_filter(d, nc, outage=(10.0, 20.0), mode="bridge")


def test_imu_rate_not_a_multiple_of_dt_is_refused(tmp_path):
    cfg = load_preset("quick")
    cfg["dataset"].update(trajectories=1, duration_s=10.0)
    cfg["imu"] = {"rate_hz": 30.0}
    with pytest.raises(ConfigError, match="imu.rate_hz"):
        datagen.generate(cfg, tmp_path / "x.h5", progress=False)


def test_navigation_grid_writes_records_and_a_figure(tmp_path):
    grid = tmp_path / "g.toml"
    grid.write_text(
        'kind = "navigation"\nname = "tiny"\nseed = 0\npreset = "quick"\nimu = "tactical"\n'
        'vehicles = 1\nduration_s = 60.0\nmaneuvers = ["zigzag"]\noutage_start_s = 30.0\n'
        'outages_s = [5.0, 20.0]\nmodes = ["ins_only", "bridge"]\nestimators = ["zero"]\n'
    )
    out = tmp_path / "out"
    assert auvsim(["stress", "--grid", str(grid), "--out", str(out)]) == 0
    rows = json.loads((out / "results.json").read_text())["rows"]
    outage = [r for r in rows if r["outage_s"] > 0]
    normal = [r for r in rows if r["outage_s"] == 0]
    assert {(r["nav_mode"], r["estimator"]) for r in outage} == {
        ("ins_only", "none"),
        ("bridge", "truth"),
        ("bridge", "zero"),
    }
    assert {(r["nav_mode"], r["estimator"]) for r in normal} == {
        ("dvl_aided", "none"),
        ("accel_update", "truth"),
        ("accel_update", "zero"),
    }
    keys = ("scenario", "imu_grade", "outage_s", "nav_mode", "estimator", "pos_error_end_m", "pos_error_pct_dt")
    for r in rows:
        for k in keys + ("vel_rmse_mps", "vertical_error_end_m", "nees_end", "rejected"):
            assert k in r
        assert r["imu_grade"] == "tactical" and r["pos_error_pct_dt"] > 0
        assert r["heading_sigma_deg"] == 0.5  # the tactical grade's heading reference (aiding.py)
        assert len(r["growth_m"]) == int(r["outage_s"] or 30) + 1 and r["growth_m"][-1] == r["pos_error_end_m"]
    assert all(r["convergence_s"] is not None for r in normal) and all(r["convergence_s"] is None for r in outage)
    # the bridge's σ scored against its errors in bridge runs only (navigation.scoring.bridge_z2)
    assert all((r["bridge_z2"] is not None) == (r["nav_mode"] == "bridge") for r in rows)
    assert all(r["bridge_z2"] > 0 for r in rows if r["nav_mode"] == "bridge")
    assert (out / "position_error.png").stat().st_size > 10_000 and "| bridge / truth |" in (
        out / "report.md"
    ).read_text()
    # each estimator's sigma is its RMSE on the calibration set, carried by its records and the report
    data = json.loads((out / "results.json").read_text())
    cal = data["calibrated_sigma_mps2"]
    assert set(cal) == {"zero", "ls4"} and all(0 < v < 0.5 for v in cal.values())
    assert {r["estimator_sigma_mps2"] for r in rows if r["estimator"] == "zero"} == {cal["zero"]}
    assert {r["estimator_sigma_mps2"] for r in rows if r["estimator"] == "truth"} == {0.003}
    assert f"zero {cal['zero']:.4f}" in (out / "report.md").read_text()
    assert "where the rollout's σ_a(τ) is not larger" in (out / "report.md").read_text()  # not a σ growth
    # and its bridge sigma its rollout error (navigation/rollout.py), tabled in the report
    roll = data["rollout_sigma_mps"]
    assert set(roll) == {"zero", "ls4"} and all(v["starts"] > 0 and v["5"] > 0 for v in roll.values())
    assert f"| zero | {roll['zero']['5']:.3f} |" in (out / "report.md").read_text()
    # the NEES per estimator and outage length (one scenario each here), normal operation at 0 s
    text = (out / "report.md").read_text()
    assert (
        "| mode / estimator | tactical, 0 s | tactical, 5 s | tactical, 20 s | outside the bounds | refused |" in text
    )
    nees = {(r["nav_mode"], r["estimator"], r["outage_s"]): r["nees_end"] for r in rows}
    assert f"| bridge / zero |  | {nees[('bridge', 'zero', 5.0)]:.1f}" in text
    assert f"| accel_update / zero | {nees[('accel_update', 'zero', 0.0)]:.1f}" in text
    bad = tmp_path / "bad.toml"
    bad.write_text(grid.read_text().replace("outages_s = [5.0, 20.0]", "outages_s = [50.0]"))
    assert auvsim(["stress", "--grid", str(bad), "--out", str(tmp_path / "o2")]) == 2
    bad.write_text(grid.read_text().replace('imu = "tactical"', 'imus = ["tactical", "ring_laser"]'))
    assert auvsim(["stress", "--grid", str(bad), "--out", str(tmp_path / "o3")]) == 2
    # a grid key overridden on the command line: the gate off, normal operation left out
    args = ["stress", "--grid", str(grid), "--out", str(tmp_path / "o4"), "--set", "innovation_gate=false"]
    more = ["--set", "normal_operation=false", "--set", "outages_s=[5.0]", "--set", "heading_aid=false"]
    assert auvsim(args + more) == 0
    data = json.loads((tmp_path / "o4" / "results.json").read_text())
    assert data["grid"]["innovation_gate"] is False and {r["outage_s"] for r in data["rows"]} == {5.0}
    assert all(r["heading_sigma_deg"] is None for r in data["rows"])
    text = (tmp_path / "o4" / "report.md").read_text()
    assert "consistency gate off" in text and "no heading reference" in text
    assert auvsim(args + ["--set", "no_equals_sign"]) == 2


class _Constant:
    """An estimator that always answers the same vdot_b [m/s²]."""

    window = 4

    def __init__(self, a):
        self.a = np.asarray(a, float)

    def predict(self, X, t, valid):
        return np.tile(self.a, (len(X), 1)), np.ones(len(X), bool)


def test_the_consistency_gate_refuses_an_implausible_bridge(tmp_path):
    """An estimator answering 2 m/s² of surge throughout a 30 s outage: the gate refuses its bridged
    velocities (the end error is INS alone's); without the gate the bridge drags the solution away."""
    import dataclasses

    p = _generate(tmp_path / "g.h5", 1, 100.0, imu="tactical")
    with open_dataset(p) as ds:
        nc, d = nav_config(ds.settings), ds.load("000000")
    tr = d["truth"]
    out = (50.0, 80.0)

    def end_error(cfg, mode, est=None):
        r = run_filter(d, cfg, outage=out, mode=mode, estimator=est, stop_s=out[1] - 0.05)
        e = r["pos_ned_m"][-1] - tr["pos_ned_m"][np.searchsorted(tr["time_s"], r["time_s"][-1])]
        return float(np.hypot(e[0], e[1])), r["rejected"]

    wild = _Constant([2.0, 0.0, 0.0]).predict
    ins, _ = end_error(nc, "ins_only")
    gated, refused = end_error(nc, "bridge", wild)
    ungated, none_refused = end_error(dataclasses.replace(nc, innovation_gate=None), "bridge", wild)
    assert refused >= 25 and none_refused == 0
    assert gated == pytest.approx(ins, rel=0.05) and ungated > 5 * ins


def test_the_accel_update_in_normal_operation_speeds_up_convergence(tmp_path):
    """Started 0.2 m/s and 1 deg off, the filter with the true vdot_b as a measurement at every ping
    (normal operation, the DVL working) has a smaller velocity error over its first 10 s than
    INS/DVL alone; the wrong constant acceleration is refused by the gate, not trusted."""
    p = _generate(tmp_path / "n.h5", 1, 60.0, imu="tactical")
    with open_dataset(p) as ds:
        nc, d = nav_config(ds.settings), ds.load("000000")
    tr = d["truth"]
    err0 = (np.full(3, 0.2 / np.sqrt(3)), np.deg2rad([0.0, 0.0, 1.0]))
    v_true = _v_ned(tr)

    def vel_error(mode, **kw):
        r = run_filter(d, nc, mode=mode, initial_error=err0, stop_s=40.0, **kw)
        k = np.searchsorted(tr["time_s"], r["time_s"])
        e = np.linalg.norm(r["vel_ned_mps"] - v_true[k], axis=1)
        return float(np.sqrt(np.mean(e[r["time_s"] <= 10.0] ** 2))), r["rejected"]

    plain, _ = vel_error("dvl_aided")
    aided, _ = vel_error("accel_update", label_truth=d["dvl"]["vdot_b_mps2"], accel_sigma=0.003)
    assert aided < 0.9 * plain, (aided, plain)  # measured: 0.065 against 0.074 m/s
    _, refused = vel_error("accel_update", estimator=_Constant([1.0, 1.0, 0.0]).predict, window=4)
    assert refused > 20
    with pytest.raises(NavigationError, match="normal operation"):
        run_filter(d, nc, mode="dvl_aided", outage=(10.0, 20.0))


def test_estimators_that_take_context_get_imu_attitude_and_depth(tmp_path):
    """A fusion-style estimator (predict(..., context=...)) sees the IMU samples of its window, the
    filter's attitude, the latest depth and the filter's IMU bias estimates. (This one, vdot_b = f + C_nbᵀ g − ω × v_b over the last
    0.2 s, only re-feeds the INS: measured 2.0 m after 30 s against 1.26 m for INS alone.)"""
    p = _generate(tmp_path / "c.h5", 1, 200.0, imu="tactical")
    with open_dataset(p) as ds:
        nc, d = nav_config(ds.settings), ds.load("000000")
    seen, biases = [], []

    class ImuVdot:
        name, window = "imu_vdot", 3

        def predict(self, X, t, valid, context=None):
            imu = context["imu"]
            seen.append(
                (t[0, 0], t[0, -1], imu["time_s"][0], imu["time_s"][-1], context["C_nb"].shape, context["depth_m"])
            )
            biases.append(np.r_[context["gyro_bias_radps"], context["accel_bias_mps2"]])
            n = max(1, int(round(0.2 / np.median(np.diff(imu["time_s"])))))
            f, w = imu["specific_force_mps2"][-n:].mean(0), imu["angular_rate_radps"][-n:].mean(0)
            g = np.array([0.0, 0.0, nc.gravity])
            a = f + context["C_nb"].T @ g - np.cross(w, X[0, -1])
            return a[None], np.ones(1, bool)

    tr = d["truth"]
    out = (100.0, 130.0)
    errs = {}
    for mode, est in (("ins_only", None), ("bridge", ImuVdot().predict)):
        r = run_filter(d, nc, outage=out, mode=mode, estimator=est, window=3, stop_s=out[1] - 0.05)
        e = r["pos_ned_m"][-1] - tr["pos_ned_m"][np.searchsorted(tr["time_s"], r["time_s"][-1])]
        errs[mode] = float(np.hypot(e[0], e[1]))
    assert len(seen) == 30
    for t0, t1, i0, i1, shape, depth in seen:
        # from the window's first stamp up to the ping being estimated (one ping after the window's last)
        assert abs(i0 - t0) < 0.011 and t1 < i1 <= t1 + 1.021 and shape == (3, 3) and np.isfinite(depth)
    assert np.isfinite(list(errs.values())).all()
    # the filter's gyro and accelerometer bias estimates [rad/s, m/s²], body FRD: estimated by then, not 0
    biases = np.array(biases)
    assert biases.shape == (30, 6) and np.isfinite(biases).all() and np.abs(biases[:, :3]).max() > 0


def test_navigate_runs_the_filter_over_a_dataset(tmp_path, capsys):
    """`auvsim navigate`: INS/DVL and the accel update with least squares on every trajectory, scored
    against the truth; with an outage, INS alone, the bridge and the accel update through it; bad
    input named, exit 2."""
    p = _generate(tmp_path / "d.h5", 2, 40.0, imu="tactical")
    out = tmp_path / "nav"
    assert auvsim(["navigate", "--data", str(p), "--out", str(out), "--estimator", "ls:4", "-q"]) == 0
    rows = json.loads((out / "results.json").read_text())["rows"]
    assert {(r["trajectory"], r["nav_mode"], r["estimator"]) for r in rows} == {
        (t, m, e) for t in ("000000", "000001") for m, e in (("dvl_aided", "none"), ("accel_update", "ls4"))
    }
    assert all(0 <= r["pos_error_end_m"] < 5 and r["vel_rmse_mps"] < 0.5 for r in rows)
    assert "| 000000 | dvl_aided / none |" in capsys.readouterr().out
    args = ["navigate", "--data", str(p), "--out", str(tmp_path / "o"), "--estimator", "zero", "--outage", "10", "30"]
    assert auvsim(args + ["--trajectories", "000001", "-q"]) == 0
    rows = json.loads((tmp_path / "o" / "results.json").read_text())["rows"]
    assert {(r["nav_mode"], r["estimator"]) for r in rows} == {
        ("ins_only", "none"),
        ("bridge", "zero"),
        ("accel_update", "zero"),
    }
    assert auvsim(args + ["--trajectories", "000009"]) == 2
    assert "no trajectories ['000009']" in capsys.readouterr().err
    assert auvsim(["navigate", "--data", str(tmp_path / "none.h5"), "--out", str(tmp_path / "x")]) == 2
    # a heading reference: the same runs, recorded in the arguments; a sigma <= 0 refused by name
    assert auvsim(args + ["--trajectories", "000001", "--heading-sigma-deg", "0.5", "-q"]) == 0
    assert json.loads((tmp_path / "o" / "results.json").read_text())["args"]["heading_sigma_deg"] == 0.5
    assert auvsim(args + ["--heading-sigma-deg", "0"]) == 2
    assert "--heading-sigma-deg: must be > 0" in capsys.readouterr().err
    # an estimate's lag: normal operation's accel update moves, INS/DVL does not; a bad lag is named
    lagged = ["navigate", "--data", str(p), "--estimator", "ls:4", "--trajectories", "000000", "-q"]
    assert auvsim(lagged + ["--out", str(tmp_path / "l0")]) == 0
    assert auvsim(lagged + ["--out", str(tmp_path / "l1"), "--accel-lag", "1.5"]) == 0
    r0, r1 = (json.loads((tmp_path / d / "results.json").read_text())["rows"] for d in ("l0", "l1"))
    assert r0[0] == r1[0] and r0[1]["pos_rmse_m"] != r1[1]["pos_rmse_m"]
    assert auvsim(lagged + ["--out", str(tmp_path / "l2"), "--accel-lag", "-1"]) == 2
    assert "--accel-lag: must be between 0 and 60 s" in capsys.readouterr().err


def test_the_report_names_the_overrides_of_a_packaged_grid():
    """A report's reproduce line carries the --set options that made its grid from the packaged one."""
    from auvsim.stress.grid import raw_grid
    from auvsim.stress.navigation_report import _overrides

    grid = raw_grid("navigation")
    assert _overrides(grid) == ""
    grid.update(innovation_gate=False, imus=["tactical"])
    assert _overrides(grid) == " --set 'imus=[\"tactical\"]' --set 'innovation_gate=false'"


def test_the_heading_row_is_the_derivative_of_the_yaw():
    """heading_row's Jacobian against central differences of the yaw of (I + [δ×]) C at tilted
    attitudes (a tilt couples the roll and pitch errors into the yaw: the C20 terms)."""
    from auvsim.navigation.filter import heading_row
    from auvsim.navigation.strapdown import exp_so3

    rng = np.random.default_rng(4)
    for _ in range(20):
        C = frames.rpy_deg_to_rotmat(rng.uniform([-40, -40, -180], [40, 40, 180]))
        yaw, h = heading_row(C)
        assert yaw == pytest.approx(np.arctan2(C[1, 0], C[0, 0]))
        num = np.empty(3)
        for a in range(3):
            d = np.zeros(3)
            d[a] = 1e-6
            num[a] = frames.wrap_angle(heading_row(exp_so3(d) @ C)[0] - heading_row(exp_so3(-d) @ C)[0]) / 2e-6
        np.testing.assert_allclose(h, num, atol=1e-6)
        assert abs(h[0]) + abs(h[1]) > 1e-3  # tilted: the roll and pitch terms are there


def test_the_depth_row_is_the_derivative_of_the_sensor_depth():
    """depth_row's Jacobian against central differences of (C r)_z under (I + [δ×]) C, for a lever
    arm off the centre at tilted attitudes (the depth sensor's lever arm makes the attitude matter)."""
    from auvsim.navigation.filter import depth_row
    from auvsim.navigation.strapdown import exp_so3

    rng = np.random.default_rng(5)
    for _ in range(20):
        C = frames.rpy_deg_to_rotmat(rng.uniform([-40, -40, -180], [40, 40, 180]))
        lever = rng.uniform(-1.0, 1.0, 3)
        offset, h = depth_row(C, lever)
        assert offset == pytest.approx((C @ lever)[2])
        num = np.empty(3)
        for a in range(3):
            d = np.zeros(3)
            d[a] = 1e-6
            num[a] = (depth_row(exp_so3(d) @ C, lever)[0] - depth_row(exp_so3(-d) @ C, lever)[0]) / 2e-6
        np.testing.assert_allclose(h, num, atol=1e-6)
        assert np.abs(h).max() > 1e-2


def test_a_heading_reference_bounds_the_heading_error_of_a_straight_run(tmp_path):
    """Started 1 deg off in heading on a straight run, INS/DVL alone keeps almost all of it (heading is
    observable only through horizontal accelerations); with a 0.5 deg heading reference at 1 Hz the
    error falls inside the filter's own 3 sigma and far below the start, and the position error
    at the end is smaller."""
    from auvsim.navigation.aiding import heading_reference

    p = _generate(tmp_path / "h.h5", 1, 100.0, imu="tactical", maneuvers=["straight"])
    with open_dataset(p) as ds:
        nc, d = nav_config(ds.settings), ds.load("000000")
    tr = d["truth"]
    err0 = (np.zeros(3), np.deg2rad([0.0, 0.0, 1.0]))
    heading = heading_reference(tr, np.deg2rad(0.5), 1.0, np.random.default_rng(0))
    out = {}
    for name, h in (("plain", None), ("aided", heading)):
        r = run_filter(d, nc, mode="dvl_aided", initial_error=err0, heading=h)
        k = np.searchsorted(tr["time_s"], r["time_s"][-1])
        e = r["pos_ned_m"][-1] - tr["pos_ned_m"][k]
        psi_sd = float(np.sqrt(r["P_diag"][-1, 8]))
        out[name] = (float(np.hypot(e[0], e[1])), psi_sd)
    assert out["plain"][1] > np.deg2rad(0.8)  # heading not observed without the reference
    assert out["aided"][1] < np.deg2rad(0.2)  # 0.5 deg over 100 samples: about 0.05 deg
    assert out["aided"][0] < 0.5 * out["plain"][0], out
    with pytest.raises(NavigationError, match="heading"):
        run_filter(d, nc, mode="dvl_aided", heading=(heading[0], heading[1][:-1], heading[2]))


def test_a_tilt_at_the_start_is_observed_through_gravity_and_removed(tmp_path):
    """initial_tilt_error_deg: the normal-operation filter starts tilted that far about north and
    east (stress.navigation.initial_errors), its P0 covering it. A 2 deg tilt leaks g sin 2 deg =
    0.34 m/s² into the horizontal acceleration; with the DVL the filter observes it (its roll and
    pitch σ fall below 0.1 deg within 60 s, where the start's is 2 deg) and the velocity error of
    the last 20 s stays below 0.03 m/s, where the INS alone would be off by metres per second."""
    from auvsim.stress.navigation import NavGridError, check_grid, initial_errors
    from auvsim.stress.navigation_report import start_errors

    grid = {"outage_start_s": 50.0, "outages_s": [5.0], "duration_s": 100.0, "initial_tilt_error_deg": 2.0}
    dv, dth = initial_errors(grid)
    assert np.allclose(dth, np.deg2rad([2.0, 2.0, 1.0])) and np.linalg.norm(dv) == pytest.approx(0.2)
    assert np.allclose(initial_errors({})[1], np.deg2rad([0.0, 0.0, 1.0]))  # unset: heading only, as before
    assert start_errors(grid) == "0.2 m/s, 1 deg in heading and 2 deg in tilt about north and about east"
    assert start_errors({}) == "0.2 m/s and 1 deg in heading"
    for bad in (45.0, float("nan")):
        with pytest.raises(NavGridError, match="grid.initial_tilt_error_deg: (must be within|expected a finite)"):
            check_grid(dict(grid, kind="navigation", initial_tilt_error_deg=bad))
    p = _generate(tmp_path / "t.h5", 1, 60.0, imu="tactical", maneuvers=["straight"])
    with open_dataset(p) as ds:
        nc, d = nav_config(ds.settings), ds.load("000000")
    tr = d["truth"]
    r = run_filter(d, nc, mode="dvl_aided", initial_error=(np.zeros(3), dth))
    assert np.sqrt(r["P_diag"][0, 6:8]).min() > np.deg2rad(1.9)
    assert np.sqrt(r["P_diag"][-1, 6:8]).max() < np.deg2rad(0.1)  # measured: 0.03 and 0.06 deg
    k = np.minimum(np.searchsorted(tr["time_s"], r["time_s"]), len(tr["time_s"]) - 1)
    late = r["time_s"] > r["time_s"][-1] - 20.0
    err = np.linalg.norm(r["vel_ned_mps"][late] - _v_ned(tr)[k[late]], axis=1)
    assert err.max() < 0.03, err.max()  # measured: 0.022 m/s (2.4 with the tilt's corrections dropped)


def test_correlated_bridge_velocities_are_not_counted_as_independent(tmp_path):
    """A bridge from a biased estimator (0.02 m/s² along x on a straight run, where vdot_b is about 0):
    its bridged velocities share one growing error. Counted as independent (each ping a new
    measurement) they drag the filter far off; counted as correlated (the n-th with σ √n,
    NavConfig.bridge_correlated) the bridge ends near INS alone."""
    import dataclasses

    p = _generate(tmp_path / "c.h5", 1, 100.0, imu="tactical", maneuvers=["straight"])
    with open_dataset(p) as ds:
        nc, d = nav_config(ds.settings), ds.load("000000")
    tr = d["truth"]
    out = (30.0, 90.0)

    def end_error(mode, nav_cfg, est=None):
        r = run_filter(d, nav_cfg, outage=out, mode=mode, estimator=est, window=4, stop_s=out[1] - 0.05)
        e = r["pos_ned_m"][-1] - tr["pos_ned_m"][np.searchsorted(tr["time_s"], r["time_s"][-1])]
        return float(np.hypot(e[0], e[1]))

    biased = _Constant([0.02, 0.0, 0.0]).predict
    ins = end_error("ins_only", nc)
    correlated = end_error("bridge", nc, biased)
    independent = end_error("bridge", dataclasses.replace(nc, bridge_correlated=False), biased)
    assert correlated < 0.5 * independent, (correlated, independent, ins)
    assert correlated < 1.5 * ins + 1.0, (correlated, ins)


def test_the_calibrated_sigma_is_the_estimators_rmse_on_another_seed(tmp_path):
    """calibrate_sigmas: the zero predictor's sigma is the RMS of the true vdot_b over the calibration
    set's pings (computed here from the DVL group, not from windows), and the set is not the
    scenarios' (another seed: other missions)."""
    from auvsim.stress.navigation import CALIBRATION_SEED_OFFSET, calibrate_sigmas

    grid = {"seed": 5, "preset": "quick", "vehicles": 1, "duration_s": 80.0, "maneuvers": ["zigzag", "straight"]}
    cal, rollouts, timing = calibrate_sigmas(grid, [], tmp_path)
    assert rollouts == {}  # no outages: nothing to bridge
    # least squares over 4 pings at 1 Hz holds at its window's centre, where its error is smaller
    # than at the ping; zero holds at no time in particular
    assert list(timing) == ["ls4"] and timing["ls4"][0] == pytest.approx(1.5, abs=0.15)
    assert timing["ls4"][1] < 0.7 * cal["ls4"], (timing, cal)
    assert calibrate_sigmas(dict(grid, align_estimates=False), [], tmp_path / "unaligned")[2] == {}
    with open_dataset(tmp_path / "calibration.h5") as ds:
        assert ds.settings.dataset.seed == 5 + CALIBRATION_SEED_OFFSET and len(ds.trajectories()) == 2
        y = np.concatenate([ds.load(t)["dvl"]["vdot_b_mps2"] for t in ds.trajectories()])
    assert cal["zero"] == pytest.approx(float(np.sqrt(np.mean(y**2))), rel=0.1)
    assert 0 < cal["ls4"] < 0.5
    # an estimator that never answers is named, not given a NaN sigma
    from auvsim.stress.navigation import NavGridError

    mute = tmp_path / "mute.py"
    mute.write_text(
        "import numpy as np\n\n\nclass Mute:\n    window = 4\n\n    def predict(self, X, t, valid):\n"
        "        return np.zeros((len(X), 3)), np.zeros(len(X), bool)\n"
    )
    with pytest.raises(NavGridError, match="answered none"):
        calibrate_sigmas(grid, [f"{mute}:Mute"], tmp_path / "again")


def test_two_estimators_of_one_name_are_both_kept():
    """Two checkpoints both named "hybrid" (the main job's two protocols) must not replace each other."""
    from auvsim.stress.navigation import _estimators

    ests = _estimators(["ls:3", "ls:3", "ls:5"])
    assert list(ests) == ["zero", "ls4", "ls3", "ls:3", "ls5"]


def test_the_bridge_holds_the_start_velocity_where_that_has_the_smaller_rollout_sigma(tmp_path):
    """hold_sigma below bridge_sigma at every τ: a biased estimator's bridge is then exactly the zero
    predictor's bridge with that σ (the velocity held from the outage start), and every bridge
    update is counted as held; above it at every τ, the estimator's own bridge is unchanged."""
    from auvsim.estimation.least_squares import ZeroPredictor
    from auvsim.navigation.rollout import RolloutSigma

    p = _generate(tmp_path / "f.h5", 1, 100.0, imu="tactical", maneuvers=["straight"])
    with open_dataset(p) as ds:
        nc, d = nav_config(ds.settings), ds.load("000000")
    out = (30.0, 90.0)
    tau = np.array([1.0, 60.0])
    low, high = RolloutSigma(tau, np.array([0.05, 0.3]), 1), RolloutSigma(tau, np.array([0.5, 5.0]), 1)
    biased = _Constant([0.02, 0.0, 0.0]).predict

    def run(est, **kw):
        return run_filter(d, nc, outage=out, mode="bridge", estimator=est, window=4, stop_s=out[1], **kw)

    held = run(biased, bridge_sigma=high, hold_sigma=low)
    zero = run(ZeroPredictor().predict, bridge_sigma=low)
    np.testing.assert_allclose(held["pos_ned_m"], zero["pos_ned_m"], rtol=0, atol=1e-9)
    assert held["bridge_held"] == 60 and zero["bridge_held"] == 0
    own = run(biased, bridge_sigma=low, hold_sigma=high)
    np.testing.assert_array_equal(own["pos_ned_m"], run(biased, bridge_sigma=low)["pos_ned_m"])
    assert own["bridge_held"] == 0


def test_only_estimators_with_their_own_rollout_sigma_fall_back():
    """The truth's bridge never falls back to the held velocity (its σ is integration error only), nor
    zero's to itself, nor a run with the fallback off."""
    from auvsim.stress.navigation import hold_sigma

    rollouts = {"zero": "zero's", "hybrid": "hybrid's"}
    assert hold_sigma({}, "hybrid", rollouts) == "zero's"
    assert hold_sigma({}, "truth", rollouts | {"truth": "x"}) is None
    assert hold_sigma({}, "zero", rollouts) is None and hold_sigma({}, "other", rollouts) is None
    assert hold_sigma({"bridge_fallback": False}, "hybrid", rollouts) is None


def test_scenarios_run_torch_on_one_thread_and_restore_it():
    """The grid's filter asks a learned estimator for one window at a time: torch on one thread
    there (more only contend between two workers), the process's setting back afterwards."""
    import torch

    from auvsim.stress.navigation import one_torch_thread

    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        with one_torch_thread():
            assert torch.get_num_threads() == 1
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_the_grids_dvl_noise_sets_the_data_and_the_filter_and_its_scale_the_filter_only(tmp_path):
    """dvl_noise_mps: the generated DVL's horizontal velocity error has that σ (within 15 % over 100
    pings and 2 axes) and the filter is tuned to it; dvl_sigma_scale multiplies the filter's beam σ
    and leaves the data alone. Out of range: refused by name."""
    from auvsim.stress.navigation import NavGridError, _dataset, check_grid, filter_config

    grid = {"preset": "quick", "outage_start_s": 50.0, "outages_s": [5.0], "duration_s": 100.0}
    sigmas = {}
    for noise in (0.01, 0.04):
        p = _dataset(dict(grid, dvl_noise_mps=noise), ["straight"], "tactical", tmp_path / f"{noise}.h5", 1, 100.0, 3)
        with open_dataset(p) as ds:
            dv = ds.load(ds.trajectories()[0])["dvl"]
            err = dv["true_velocity_dvl_mps"][:, :2] - dv["velocity_dvl_mps"][:, :2]
            assert float(np.std(err)) == pytest.approx(noise, rel=0.15)
            sigmas[noise] = filter_config(grid, ds.settings).beam_sigma
            scaled = filter_config(dict(grid, dvl_sigma_scale=3.0), ds.settings).beam_sigma
            assert scaled == pytest.approx(3 * sigmas[noise], rel=1e-12)
    assert sigmas[0.04] == pytest.approx(4 * sigmas[0.01], rel=1e-9)
    for key, bad in (("dvl_noise_mps", 0.0), ("dvl_noise_mps", float("nan")), ("dvl_sigma_scale", -1.0)):
        with pytest.raises(NavGridError, match=f"grid.{key}"):
            check_grid(dict(grid, kind="navigation", **{key: bad}))


def test_the_grids_regime_pings_and_per_maneuver_calibration_reach_the_rollout_tables(tmp_path):
    """rollout_regime_pings: calibrate_sigmas' rollout tables are binned by the velocity spread of that
    many pings (their regime_pings); without it or with 0 by the window amplitude; 1 or below 0
    refused by name."""
    from auvsim.stress.navigation import NavGridError, calibrate_sigmas, check_grid

    grid = {"preset": "quick", "vehicles": 1, "maneuvers": ["straight", "zigzag"], "outage_start_s": 60.0}
    grid |= {"outages_s": [30.0], "duration_s": 200.0, "seed": 4}
    for pings, expect in ((None, None), (0, None), (20, 20)):  # 0: by the window amplitude, as unset
        g = grid if pings is None else dict(grid, rollout_regime_pings=pings)
        _, rollouts, _ = calibrate_sigmas(g, ["zero"], tmp_path / f"{pings}")
        assert rollouts["zero"].regime_pings == expect
    # calibration_per_maneuver: the rollouts on a second set flying each maneuver alone (its files),
    # another σ from the same number of starts; the RMSE stays the first set's
    rmse, mixed, _ = calibrate_sigmas(grid, ["zero"], tmp_path / "mixed")
    rmse2, alone, _ = calibrate_sigmas(dict(grid, calibration_per_maneuver=True), ["zero"], tmp_path / "alone")
    assert sorted(p.name for p in (tmp_path / "alone").glob("*.h5")) == [
        "calibration.h5", "calibration_straight.h5", "calibration_zigzag.h5"
    ]  # fmt: skip
    assert rmse2 == rmse and alone["zero"].starts == mixed["zero"].starts
    assert not np.allclose(alone["zero"].sigma_mps, mixed["zero"].sigma_mps)
    for bad in (1, -3):
        with pytest.raises(NavGridError, match="grid.rollout_regime_pings: must be 0 .* or >= 2"):
            check_grid(dict(grid, kind="navigation", rollout_regime_pings=bad))
    with pytest.raises(NavGridError, match="grid.rollout_regime_pings: 500 pings .* leave no room"):
        calibrate_sigmas(dict(grid, rollout_regime_pings=500), ["zero"], tmp_path / "long")


def test_the_rollout_sigma_is_read_at_the_time_since_the_last_measured_ping(tmp_path, monkeypatch):
    """The rollout tables count τ from each start's last measured ping (navigation.rollout), so the
    filter reads them so: with σ(τ) = 0.1 τ, the n-th bridge update of an outage that starts between
    two pings is applied with 0.1 (t_n − t_last measured) √n, not 0.1 (t_n − outage start) √n (up to
    one ping interval too early, where σ grows fastest)."""
    from auvsim.navigation import filter as nav_filter
    from auvsim.navigation.rollout import RolloutSigma

    p = _generate(tmp_path / "f.h5", 1, 60.0, imu="tactical", maneuvers=["straight"])
    with open_dataset(p) as ds:
        nc, d = nav_config(ds.settings), ds.load("000000")
    td = d["dvl"]["time_s"][d["dvl"]["bottom_lock"].astype(bool)]
    out = (float(td[29] + 0.6 * (td[30] - td[29])), float(td[40]))  # 60 % of the way to the next ping
    seen = []
    update = nav_filter.ErrorStateEKF.update_velocity_change

    def spy(self, dv_b, sigma):
        seen.append(sigma)
        return update(self, dv_b, sigma)

    monkeypatch.setattr(nav_filter.ErrorStateEKF, "update_velocity_change", spy)
    tau = np.array([1.0, 20.0])
    table = RolloutSigma(tau, 0.1 * tau, 1, floor=1e-6)
    run_filter(d, nc, outage=out, mode="bridge", estimator=_Constant([0.0, 0.0, 0.0]).predict, window=4,
               stop_s=out[1], bridge_sigma=table)  # fmt: skip
    t_out = td[(td >= out[0]) & (td < out[1])]
    n = np.arange(1, len(t_out) + 1)
    assert len(seen) == len(t_out) == 10
    np.testing.assert_allclose(seen, 0.1 * (t_out - td[29]) * np.sqrt(n), rtol=1e-9)


def test_the_calibration_flies_calibration_vehicles_per_maneuver(tmp_path):
    """calibration_vehicles sets how many vehicles per maneuver the calibration sets fly (the first,
    mixed set and the per-maneuver ones), independently of the scenarios' `vehicles`; below 1 refused."""
    from auvsim.stress.navigation import NavGridError, calibrate_sigmas, check_grid

    grid = {"preset": "quick", "vehicles": 1, "maneuvers": ["straight", "zigzag"], "outage_start_s": 60.0}
    grid |= {"outages_s": [20.0], "duration_s": 200.0, "seed": 4, "calibration_per_maneuver": True}
    _, one, _ = calibrate_sigmas(grid, ["zero"], tmp_path / "one")
    _, three, _ = calibrate_sigmas(dict(grid, calibration_vehicles=3), ["zero"], tmp_path / "three")
    for name, n in (("calibration.h5", 6), ("calibration_straight.h5", 3), ("calibration_zigzag.h5", 3)):
        with open_dataset(tmp_path / "three" / name) as ds:
            assert len(ds.trajectories()) == n, name
    assert three["zero"].starts == 3 * one["zero"].starts
    with pytest.raises(NavGridError, match="grid.calibration_vehicles: must be >= 1"):
        check_grid(dict(grid, kind="navigation", calibration_vehicles=0))


def test_bridge_z2_scores_the_bridged_velocities_against_the_truth():
    """bridge_z2: mean |applied − true|² / (3 σ²) over the bridge updates, the truth a body velocity
    ramping 0.1 m/s² in surge: against its change since the first update with the clone (that
    update, zero by construction, left out), against the velocity itself without; None without
    updates to score."""
    from auvsim.navigation.scoring import bridge_z2

    t = np.arange(0.0, 10.0001, 0.01)
    tr = {"time_s": t, "v_b_mps": np.c_[1.0 + 0.1 * t, np.zeros_like(t), np.zeros_like(t)]}
    # updates at 2, 3, 4 s: true change 0, 0.1, 0.2 m/s; errors (0.02, 0.02, 0.02) and (0.04, 0, 0)
    change = [[2.0, 0.0, 0.0, 0.0, 0.02], [3.0, 0.12, 0.02, 0.02, 0.02], [4.0, 0.24, 0.0, 0.0, 0.02]]
    assert bridge_z2({"bridge_log": np.array(change)}, tr) == pytest.approx((1.0 + 4.0 / 3.0) / 2)
    # absolute velocities 1.2, 1.3, 1.4 m/s, the first 0.02 off in surge with σ 0.02: 1/3 more to average
    absolute = [[2.0, 1.22, 0.0, 0.0, 0.02], [3.0, 1.32, 0.02, 0.02, 0.02], [4.0, 1.44, 0.0, 0.0, 0.02]]
    assert bridge_z2({"bridge_log": np.array(absolute)}, tr, clone=False) == pytest.approx(
        (1.0 / 3.0 + 1.0 + 4.0 / 3.0) / 3
    )
    assert bridge_z2({"bridge_log": np.array(change[:1])}, tr) is None and bridge_z2({}, tr, clone=False) is None


def test_a_grid_maneuver_entry_can_mix_maneuvers_segment_after_segment(tmp_path):
    """ "a+b" flies random missions mixing a and b (so the speed changes where b is speed_change),
    "mixed" every maneuver of a default random mission; an unknown one in a mix is named (exit 2)."""
    from auvsim.guidance.maneuvers import random_kinds
    from auvsim.stress.grid import raw_grid
    from auvsim.stress.navigation import _dataset, _kinds

    assert _kinds("zigzag") == ["zigzag"] and _kinds("straight+speed_change") == ["straight", "speed_change"]
    assert _kinds("mixed") == random_kinds(default_only=True) and "speed_change" in _kinds("mixed")
    spread = {}
    for entry in ("straight", "straight+speed_change"):
        p = _dataset(raw_grid("navigation"), _kinds(entry), "tactical", tmp_path / f"{entry}.h5", 2, 150.0, 3)
        with open_dataset(p) as ds:
            surge = [ds.load(t, groups=("truth",))["truth"]["v_b_mps"][:, 0] for t in ds.trajectories()]
        spread[entry] = max(float(np.ptp(u[1000:])) for u in surge)  # after the first 10 s
    assert spread["straight"] < 0.1 < spread["straight+speed_change"], spread
    out = tmp_path / "bad"
    assert auvsim(["stress", "--grid", "navigation", "--set", 'maneuvers=["zigzag+loop"]', "--out", str(out)]) == 2
