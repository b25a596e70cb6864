"""The bridge against a stochastic clone of the filter's state at the outage start
(ErrorStateEKF.clone_velocity, update_velocity_change), the accel update's σ in an outage, and the
rollout σ's amplitude bin chosen at the outage start."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.stats import chi2

from auvsim.data.reader import open_dataset
from auvsim.navigation import strapdown
from auvsim.navigation.filter import ErrorStateEKF, NavConfig, NavigationError, run_filter
from auvsim.navigation.rollout import RolloutSigma
from auvsim.navigation.tuning import nav_config

from .test_navigation import _Constant, _generate, _v_ned


def test_the_cloned_covariance_stays_that_of_a_linear_map_of_the_15_states():
    """Without process noise, 21 states made of 15 (the clones a copy of δv and ψ at the start) keep
    a covariance of rank 15 however long they are propagated: [Φ; S] P0 [Φ; S]ᵀ. A cross block
    left unpropagated (or propagated with Φᵀ) makes the matrix full rank or indefinite; the
    15-state block is the same as without clones, and the clones' own block does not move."""
    rng = np.random.default_rng(0)
    K = 501
    t = np.arange(K) * 0.01
    f = np.tile([0.0, 0.0, -9.81], (K, 1)) + 0.3 * rng.standard_normal((K, 3))
    w = 0.05 * rng.standard_normal((K, 3))
    zero = np.zeros((0, 3))
    nav = ErrorStateEKF(NavConfig(), np.zeros(3), np.array([1.5, 0.2, 0.0]), np.eye(3))
    A = rng.standard_normal((15, 15))
    nav.P = A @ A.T / 15 + np.eye(15)
    plain = nav.P.copy()
    nav.clone_velocity()
    clone_block = nav.P[15:, 15:].copy()
    g, noise = np.array([0.0, 0.0, 9.81]), np.zeros(4)
    rec = (zero, zero, np.zeros((0, 15)), np.zeros((0, 6, 6)), np.zeros((0, 3, 3)))
    args = (t, f, w, zero, zero, False, True, g, noise)
    strapdown.propagate_run(0, K - 1, *args, nav.p.copy(), nav.v.copy(), nav.C.copy(), nav.ba, nav.bg, plain, rec)
    strapdown.propagate_run(0, K - 1, *args, nav.p, nav.v, nav.C, nav.ba, nav.bg, nav.P, rec)
    np.testing.assert_allclose(nav.P[:15, :15], plain, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(nav.P[15:, 15:], clone_block)
    ev = np.linalg.eigvalsh(nav.P)
    assert ev.min() > -1e-9 * ev.max() and np.all(np.abs(ev[:6]) < 1e-9 * ev.max()), ev[:7]
    assert ev[6] > 1e3 * np.abs(ev[:6]).max()  # a gap: rank 15, not a matrix that is small everywhere
    # right after the clone the change is known exactly (H P Hᵀ = 0): no gain, P stays as it was
    nav.clone_velocity()
    before = nav.P.copy()
    assert nav.update_velocity_change(np.zeros(3), 1.0) == 0.0
    np.testing.assert_allclose(nav.P, before, rtol=0, atol=1e-9 * np.abs(before).max())
    nav.drop_clone()
    assert nav.P.shape == (15, 15) and nav.v0 is None
    with pytest.raises(NavigationError, match="needs a clone"):
        nav.update_velocity_change(np.zeros(3), 1.0)


def test_the_cloned_bridge_is_consistent_where_an_absolute_one_is_overconfident(tmp_path):
    """The true acceleration bridged through a 50 s outage, each ping counted as independent with a
    σ of 0.005 m/s + 0.001 m/s per second (about its 1 Hz trapezoid error): against the clone the
    position and velocity NEES over M = 12 runs stay below the 97.5 % χ²(3M)/M bound at 10, 30
    and 49 s into the outage (measured 1.8-3.8; the upper bound only: a σ on the safe side is
    allowed). As an absolute velocity (the filter's own at the start plus the change, the bridge
    before the clone) the start velocity's error counts as new information every ping: measured
    velocity NEES 14 at 10 s, position NEES 13 at 30 s."""
    p = _generate(tmp_path / "mc.h5", 12, 100.0, seed=3)
    out = (40.0, 90.0)
    nees = {True: [], False: []}
    with open_dataset(p) as ds:
        nc = nav_config(ds.settings)
        for tid in ds.trajectories():
            d = ds.load(tid)
            tr = d["truth"]
            for clone in nees:
                c = dataclasses.replace(
                    nc, bridge_clone=clone, bridge_correlated=False, bridge_sigma0=0.005, bridge_sigma_rate_truth=0.001
                )
                r = run_filter(d, c, outage=out, mode="bridge", label_truth=d["dvl"]["vdot_b_mps2"], stop_s=89.5)
                ks = np.searchsorted(r["time_s"], [50.0, 70.0, 89.0])
                kt = np.searchsorted(tr["time_s"], r["time_s"][ks])
                ep, ev = r["pos_ned_m"][ks] - tr["pos_ned_m"][kt], r["vel_ned_mps"][ks] - _v_ned(tr)[kt]
                B = r["P_pos_vel"][ks]
                nees[clone].append(
                    [
                        np.einsum("ka,kab,kb->k", ep, np.linalg.inv(B[:, :3, :3]), ep),
                        np.einsum("ka,kab,kb->k", ev, np.linalg.inv(B[:, 3:, 3:]), ev),
                    ]
                )
    M = len(nees[True])
    hi = chi2.ppf(0.975, 3 * M) / M
    cloned, absolute = np.mean(nees[True], axis=0), np.mean(nees[False], axis=0)
    assert np.all(cloned < hi), (cloned, hi)
    assert absolute.max() > 2 * hi, (absolute, hi)


def test_a_biased_accel_update_in_an_outage_is_weighted_by_its_rollout_sigma(tmp_path):
    """A constant 0.02 m/s² along x on a straight run (where vdot_b is about 0) as the accel update
    through a 60 s outage: with its σ the calibration RMSE (0.02) the filter follows it and ends
    far off; with a rollout table stating σ_a = 0.2 m/s² it ends near INS alone."""
    p = _generate(tmp_path / "c.h5", 1, 100.0, imu="tactical", maneuvers=["straight"])
    with open_dataset(p) as ds:
        nc, d = nav_config(ds.settings), ds.load("000000")
    tr = d["truth"]
    out = (30.0, 90.0)
    biased = _Constant([0.02, 0.0, 0.0]).predict
    tau = np.array([1.0, 60.0])
    wide = RolloutSigma(tau, np.array([0.05, 1.0]), 1, accel_mps2=np.array([np.nan, 0.2]))

    def end_error(mode, **kw):
        r = run_filter(d, nc, outage=out, mode=mode, estimator=biased, window=4, stop_s=89.95, **kw)
        e = r["pos_ned_m"][-1] - tr["pos_ned_m"][np.searchsorted(tr["time_s"], r["time_s"][-1])]
        return float(np.hypot(e[0], e[1]))

    ins = end_error("ins_only")
    trusted = end_error("accel_update", accel_sigma=0.02)
    weighted = end_error("accel_update", accel_sigma=0.02, bridge_sigma=wide)
    assert trusted > 3 * ins + 2.0, (trusted, ins)
    assert weighted < 1.2 * ins + 0.5, (weighted, ins)
    assert wide.accel(0.5) == pytest.approx(0.2) and wide.accel(100.0) == pytest.approx(0.2)
    assert np.isnan(RolloutSigma(tau, np.array([0.05, 1.0]), 1).accel(5.0))


def test_the_bridge_reads_its_sigma_in_the_amplitude_bin_of_the_outage_start(tmp_path):
    """A biased bridge (0.02 m/s² along x on a straight run) with a rollout table of two bins, a tight
    σ for calm starts and a wide one for lively ones: the straight run's last window (amplitude about
    the DVL noise's, 0.03 m/s²) falls in the calm bin when the edge is 1 m/s² and the bridge drags
    the filter off; with the edge at 1e-6 m/s² it falls in the lively bin and ends near INS alone."""
    p = _generate(tmp_path / "c.h5", 1, 100.0, imu="tactical", maneuvers=["straight"])
    with open_dataset(p) as ds:
        nc, d = nav_config(ds.settings), ds.load("000000")
    tr = d["truth"]
    out = (30.0, 90.0)
    tau = np.array([1.0, 60.0])
    calm = RolloutSigma(tau, np.array([0.001, 0.002]), 10)
    lively = RolloutSigma(tau, np.array([1.0, 50.0]), 10)
    nc = dataclasses.replace(nc, bridge_correlated=False, innovation_gate=None)

    def end_error(mode, edge=None):
        table = None if edge is None else dataclasses.replace(calm, edges=np.array([edge]), bins=(calm, lively))
        r = run_filter(
            d,
            nc,
            outage=out,
            mode=mode,
            estimator=_Constant([0.02, 0.0, 0.0]).predict,
            stop_s=89.95,
            bridge_sigma=table,
        )
        e = r["pos_ned_m"][-1] - tr["pos_ned_m"][np.searchsorted(tr["time_s"], r["time_s"][-1])]
        return float(np.hypot(e[0], e[1]))

    ins = end_error("ins_only")
    calm_start, lively_start = end_error("bridge", 1.0), end_error("bridge", 1e-6)
    assert calm_start > 3 * ins + 2.0, (calm_start, ins)
    assert lively_start < 1.2 * ins + 0.5, (lively_start, ins)
