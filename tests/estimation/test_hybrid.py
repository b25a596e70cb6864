"""The hybrid estimator: least squares plus a bounded correction that fades outside the
training range (auvsim/estimation/hybrid.py)."""

from __future__ import annotations

import numpy as np
import pytest

from auvsim.estimation.amplitude import window_amplitude
from auvsim.estimation.cnn_lstm import CNNLSTMConfig, CNNLSTMEstimator
from auvsim.estimation.hybrid import BOUND_SIGMAS, EDGE_PERCENTILE, HybridEstimator
from auvsim.estimation.interface import load_estimator
from auvsim.estimation.least_squares import LeastSquares


def _windows(m=200, n=10, amp=0.05, seed=0):
    """Windows of a sinusoidal surge/sway motion with noise: X [m, n, 3], t, valid, y (the true
    acceleration at the last sample)."""
    rng = np.random.default_rng(seed)
    t0 = rng.uniform(0, 100, m)
    t = t0[:, None] + np.arange(n)[None, :]
    w = 2 * np.pi / 20
    ph = rng.uniform(0, 2 * np.pi, (m, 1, 3))
    X = 1.5 * (np.arange(3) == 0) + amp / w * np.sin(w * t[..., None] + ph) + rng.normal(0, 0.005, (m, n, 3))
    y = amp * np.cos(w * t[:, -1, None] + ph[:, 0, :])
    return X, t, np.ones((m, n), bool), y


def test_window_amplitude_by_hand():
    X = np.zeros((1, 4, 3))
    X[0, :, 0] = [0.0, 0.1, 0.1, 0.4]  # accelerations 0.1, 0, 0.3 over 1 s steps
    t = np.array([[0.0, 1.0, 2.0, 3.0]])
    v = np.ones((1, 4), bool)
    assert window_amplitude(X, t, v)[0] == pytest.approx(np.sqrt((0.01 + 0 + 0.09) / 3))
    v[0, 2] = False  # only the first step has both ends valid
    assert window_amplitude(X, t, v)[0] == pytest.approx(0.1)
    assert np.isnan(window_amplitude(X, t, np.zeros((1, 4), bool))[0])
    X[0, :, 2] = [0.0, 0.2, 0.0, 0.0]  # a second axis: 0.2, -0.2 over the first two steps
    v[:] = True
    assert window_amplitude(X, t, v, per_axis=True)[0] == pytest.approx(
        [np.sqrt((0.01 + 0 + 0.09) / 3), 0.0, np.sqrt((0.04 + 0.04 + 0) / 3)]
    )
    assert window_amplitude(X, t, v)[0] == pytest.approx(np.sqrt((0.01 + 0.09 + 0.04 + 0.04) / 3))


def _hybrid(seed=0, gate_axes="all"):
    X, t, v, y = _windows()
    cnn = CNNLSTMEstimator(CNNLSTMConfig(window=10), name="corr", seed=seed)  # untrained: some correction
    cnn.set_normalisation(X, v, y - LeastSquares(4).predict(X, t, v)[0])
    return HybridEstimator.calibrate(4, cnn, X, t, v, y, gate_axes=gate_axes), (X, t, v, y)


def test_calibration_bound_and_edge():
    h, (X, t, v, y) = _hybrid()
    r = y - LeastSquares(4).predict(X, t, v)[0]
    assert np.allclose(h.bound, BOUND_SIGMAS * r.std(0))
    assert h.amp_edge == pytest.approx(np.percentile(window_amplitude(X, t, v, 10), EDGE_PERCENTILE))
    each, _ = _hybrid(gate_axes="each")
    per_axis = window_amplitude(X, t, v, 10, per_axis=True)
    assert each.amp_edge == pytest.approx(np.percentile(per_axis, EDGE_PERCENTILE, axis=0))
    assert np.allclose(each.bound, h.bound)


def test_inside_the_range_it_adds_the_bounded_correction():
    h, (X, t, v, y) = _hybrid()
    a, ok = h.predict(X, t, v)
    a_ls, _ = LeastSquares(4).predict(X, t, v)
    c, _ = h.correction.predict(X, t, v)
    g = h.gate(X, t, v)
    assert ok.all() and g.shape == a.shape and (g == 1).mean() > 0.9
    assert np.allclose(a, a_ls + g * h.bound * np.tanh(c / h.bound), atol=1e-12)
    assert np.all(np.abs(a - a_ls) <= h.bound + 1e-12)
    assert np.abs(a - a_ls).max() > 1e-4  # the correction is not trivially zero


@pytest.mark.parametrize("k", [2, 4, 8])
def test_outside_the_range_it_falls_back_to_least_squares(k):
    h, _ = _hybrid()
    X, t, v, y = _windows(amp=0.05 * 2 * k, seed=1)  # accelerations 2k x the training ones
    a, ok = h.predict(X, t, v)
    a_ls, ok_ls = LeastSquares(4).predict(X, t, v)
    assert np.array_equal(ok, ok_ls)
    assert np.mean(h.gate(X, t, v) == 0) > 0.95
    # it follows the large accelerations as least squares does (not the network's saturated output)
    err_h = np.sqrt(np.mean(np.sum((a - y) ** 2, 1)))
    err_ls = np.sqrt(np.mean(np.sum((a_ls - y) ** 2, 1)))
    assert err_h <= err_ls * 1.01


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_one_axis_outside_the_range_falls_back_on_that_axis_only(axis):
    """gate_axes="each": one axis's accelerations 8 x the training ones (the others as trained):
    that axis's correction fades and its estimate is least squares', the other axes keep theirs.
    The gate over all axes at once (the default) fades all three."""
    h, (X, t, v, y) = _hybrid(gate_axes="each")
    Xs = X.copy()
    mean = X[:, :, axis].mean(1, keepdims=True)
    Xs[:, :, axis] = mean + 8 * (X[:, :, axis] - mean)
    a, _ = h.predict(Xs, t, v)
    a_in, _ = h.predict(X, t, v)
    a_ls, _ = LeastSquares(4).predict(Xs, t, v)
    g = h.gate(Xs, t, v)
    others = [k for k in range(3) if k != axis]
    assert np.mean(g[:, axis] == 0) > 0.95 and np.mean(g[:, others] == 1) > 0.9
    assert np.allclose(a[g[:, axis] == 0, axis], a_ls[g[:, axis] == 0, axis], atol=1e-12)
    c, _ = h.correction.predict(Xs, t, v)  # the correction sees the scaled window on the other axes too
    assert np.allclose(a[:, others], a_ls[:, others] + (g * h.bound * np.tanh(c / h.bound))[:, others], atol=1e-12)
    assert np.abs(a[:, others] - a_ls[:, others]).max() > 1e-4 and not np.allclose(a_in, a_ls)
    old = HybridEstimator(4, h.correction, h.bound, np.percentile(window_amplitude(X, t, v, 10), 99), gate_axes="all")
    g_old = old.gate(Xs, t, v)
    assert np.array_equal(g_old[:, 0], g_old[:, 1]) and np.mean(g_old[:, others] == 0) > 0.9


def test_the_correction_share_fitted_on_validation_windows(tmp_path):
    """fit_scale: with labels y = a_ls + s · c (c the gated, bounded correction) it recovers s per
    axis (0.3, 0, 1 here: an axis whose correction does not help falls back to least squares), clips
    a share outside [0, 1], predicts a_ls + α c, and the checkpoint keeps α; a bad one is refused."""
    h, (X, t, v, _) = _hybrid()
    a_ls, _ = LeastSquares(4).predict(X, t, v)
    a_core, c, ok = h.terms(X, t, v)
    assert np.allclose(a_core, a_ls) and ok.all()
    np.testing.assert_allclose(h.fit_scale(X, t, v, a_ls + np.array([0.3, 0.0, 1.0]) * c), [0.3, 0.0, 1.0], atol=1e-9)
    np.testing.assert_allclose(h.predict(X, t, v)[0], a_ls + np.array([0.3, 0.0, 1.0]) * c, atol=1e-12)
    assert np.allclose(h.fit_scale(X, t, v, a_ls + np.array([2.0, -1.0, 0.5]) * c), [1.0, 0.0, 0.5])
    h.save(tmp_path / "h.pt")
    back = load_estimator(str(tmp_path / "h.pt"))
    assert np.allclose(back.scale, [1.0, 0.0, 0.5])
    assert np.allclose(back.predict(X, t, v)[0], h.predict(X, t, v)[0], atol=1e-12)
    with pytest.raises(ValueError, match="scale"):
        HybridEstimator(4, h.correction, h.bound, h.amp_edge, scale=[1.5, 0.0, 0.0])


def test_the_correction_share_every_group_supports():
    """fit_scale(groups=...): α per group, and per axis the least of them: two halves of the windows
    whose labels support shares (0.8, 0.2, 1) and (0.4, 0.6, 1) give (0.4, 0.2, 1), where the pool
    gives about their mean; a group below MIN_GROUP_WINDOWS windows has no say."""
    from auvsim.estimation.hybrid import MIN_GROUP_WINDOWS

    h, (X, t, v, _) = _hybrid()
    a_ls, _ = LeastSquares(4).predict(X, t, v)
    _, c, _ = h.terms(X, t, v)
    M = len(X)
    groups = np.where(np.arange(M) < M // 2, "a", "b")
    share = np.where((groups == "a")[:, None], [0.8, 0.2, 1.0], [0.4, 0.6, 1.0])
    y = a_ls + share * c
    np.testing.assert_allclose(h.fit_scale(X, t, v, y, groups=groups), [0.4, 0.2, 1.0], atol=1e-9)
    pooled = h.fit_scale(X, t, v, y)
    assert np.all(pooled[:2] > np.array([0.4, 0.2]) + 0.05) and np.all(pooled[:2] < np.array([0.8, 0.6]) - 0.05)
    few = groups.copy()
    few[: M - MIN_GROUP_WINDOWS + 1] = "b"  # group "a" keeps MIN_GROUP_WINDOWS - 1 windows
    few[M - MIN_GROUP_WINDOWS + 1 :] = "a"
    share = np.where((few == "a")[:, None], [0.0, 0.0, 0.0], [0.5, 0.5, 0.5])
    np.testing.assert_allclose(h.fit_scale(X, t, v, a_ls + share * c, groups=few), [0.5, 0.5, 0.5], atol=1e-9)


def test_a_checkpoint_without_gate_axes_keeps_its_one_edge(tmp_path):
    """A hybrid saved before gate_axes existed (one amplitude edge, no gate_axes) loads with that gate."""
    h, (X, t, v, y) = _hybrid()
    edge = float(np.percentile(window_amplitude(X, t, v, 10), EDGE_PERCENTILE))
    old = HybridEstimator(4, h.correction, h.bound, edge, gate_axes="all")
    state = {k: v for k, v in old.hybrid_state().items() if k not in ("gate_axes", "scale")}
    h.correction.save(tmp_path / "old.pt", hybrid=state)
    back = load_estimator(str(tmp_path / "old.pt"))
    assert back.gate_axes == "all" and back.amp_edge.shape == () and np.array_equal(back.scale, np.ones(3))
    assert np.allclose(back.predict(X, t, v)[0], old.predict(X, t, v)[0], atol=1e-12)


def test_checkpoint_round_trip(tmp_path):
    h, (X, t, v, y) = _hybrid()
    h.save(tmp_path / "h.pt", label="vdot_b")
    back = load_estimator(str(tmp_path / "h.pt"))
    assert isinstance(back, HybridEstimator) and back.checkpoint["label"] == "vdot_b"
    assert np.allclose(back.predict(X, t, v)[0], h.predict(X, t, v)[0], atol=1e-12)


@pytest.mark.parametrize("scale_by", ["trajectory", "pool"])
def test_training_fits_the_share_the_way_it_is_told(monkeypatch, scale_by):
    """fit_hybrid hands fit_scale the validation windows' trajectory ids (scale_by "trajectory",
    the default) or none ("pool"); anything else is refused before training."""
    from auvsim.data.windows import Windows
    from auvsim.training import hybrid as training_hybrid

    X, t, v, y = _windows()
    M = len(X)
    w = Windows(X, t, v, y, np.where(np.arange(M) < M // 2, "a", "b"), np.arange(M))
    seen = {}
    monkeypatch.setattr(
        HybridEstimator, "fit_scale", lambda self, X, t, valid, y, groups=None: seen.update(groups=groups)
    )
    training_hybrid.fit_hybrid(w, w, 4, 0, 1, scale_by=scale_by)
    assert (seen["groups"] is None) == (scale_by == "pool")
    if scale_by == "trajectory":
        assert np.array_equal(seen["groups"], w.tid)
    with pytest.raises(ValueError, match="scale_by"):
        training_hybrid.fit_hybrid(w, w, 4, 0, 1, scale_by="median")
