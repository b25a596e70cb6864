"""The headroom bound's fits (experiments/headroom.py) against the linear filter and known dynamics."""

from __future__ import annotations

import numpy as np
import pytest

from auvsim.data.windows import Windows, windows_from_arrays
from auvsim.estimation.linear_filter import _ridge, differences
from experiments.headroom import BLOCKS, cross_fit_mask, design, fit, predict, score_fold, stretches

WINDOW = 9


def _windows(rule, trajectories=2, n=400, seed=0, noise=0.002) -> Windows:
    """Windows of random-walk velocities at 1 Hz whose labels follow rule(v [J, 3]) -> [J, 3] plus noise."""
    rng = np.random.default_rng(seed)
    parts = []
    for k in range(trajectories):
        v = np.cumsum(rng.normal(0, 0.05, (n, 3)), axis=0) + [1.5, 0, 0]
        t = np.arange(n, dtype=float)
        y = rule(v) + rng.normal(0, noise, (n, 3))
        X, T, V, Y, idx = windows_from_arrays(v, t, y, WINDOW)
        parts.append(Windows(X, T, V, Y, np.full(len(Y), f"t{k}", dtype=object), idx))
    return Windows.concat(parts)


def _newest_differences(v):
    d = np.zeros_like(v)
    d[1:] = np.diff(v, axis=0)
    return d


def test_the_own_axis_family_is_the_linear_filter_fit():
    """Same design and ridge as auvsim.estimation.linear_filter (the sea-only filter of the folds)."""
    w = _windows(lambda v: 0.8 * _newest_differences(v))
    d, ok = differences(w.X, w.t, w.valid, 4)
    for ridge in (0.0, 0.1, 10.0):
        gains, offset = _ridge(d[ok], w.y[ok], ridge, None)
        As, ok2, n_diff = design(w, 4, "linear filter")
        weights = fit([A[ok2] for A in As], w.y[ok2], ridge, n_diff)
        for k in range(3):
            np.testing.assert_allclose(weights[k], np.r_[offset[k], gains[k]], rtol=1e-9, atol=1e-12)


def test_only_the_cross_axis_families_learn_a_cross_axis_dynamics():
    """Surge acceleration = 0.6 × the newest sway difference: the own-axis filter cannot see it, the
    cross-axis families reach the label noise; the quadratic one also learns a velocity product."""

    def cross(v):
        a = np.zeros_like(v)
        a[:, 0] = 0.6 * _newest_differences(v)[:, 1]
        return a

    w = _windows(cross)
    errs = {}
    for family in ("linear filter", "cross-axis filter", "cross-axis + velocity"):
        As, ok, n_diff = design(w, 2, family)
        a = predict([A[ok] for A in As], fit([A[ok] for A in As], w.y[ok], 0.0, n_diff))
        errs[family] = np.sqrt(np.mean((a[:, 0] - w.y[ok, 0]) ** 2))
    assert errs["cross-axis filter"] < 0.0025 and errs["cross-axis + velocity"] < 0.0025
    assert errs["linear filter"] > 5 * errs["cross-axis filter"]

    w = _windows(lambda v: np.c_[0.02 * v[:, 0] * v[:, 1], np.zeros(len(v)), np.zeros(len(v))])
    As, ok, n_diff = design(w, 2, "cross-axis + velocity")
    a = predict([A[ok] for A in As], fit([A[ok] for A in As], w.y[ok], 0.0, n_diff))
    assert np.sqrt(np.mean((a[:, 0] - w.y[ok, 0]) ** 2)) < 0.0025
    As, ok, n_diff = design(w, 2, "cross-axis filter")
    a = predict([A[ok] for A in As], fit([A[ok] for A in As], w.y[ok], 0.0, n_diff))
    assert np.sqrt(np.mean((a[:, 0] - w.y[ok, 0]) ** 2)) > 0.005


def test_a_cross_fit_never_sees_a_ping_of_the_stretch_it_predicts():
    w = _windows(lambda v: 0 * v, trajectories=3, n=200)
    block = stretches(w)
    for tid in np.unique(w.tid):
        m = w.tid == tid
        assert set(block[m]) == set(range(BLOCKS))
        assert (np.diff(block[m][np.argsort(w.ping[m])]) >= 0).all()  # contiguous in time
    for b in range(BLOCKS):
        keep = cross_fit_mask(w, block, b)
        assert not (keep & (block == b)).any()
        for tid in np.unique(w.tid):
            held = set()
            for p in w.ping[(w.tid == tid) & (block == b)]:
                held |= set(range(p - WINDOW + 1, p + 1))
            for p in w.ping[keep & (w.tid == tid)]:
                assert not held & set(range(p - WINDOW + 1, p + 1))
        assert keep.sum() > 0.6 * len(w)


def test_score_fold_bounds_a_regime_the_training_data_lacks():
    """Training regime: surge acceleration 0.8 × its newest difference; test regime: 0.3 ×. Fitted on the
    training regime the filter misses by 0.5 × the differences; the same-regime cross-fit and the in-sample
    fit reach the label noise, the in-sample one no worse."""
    train = _windows(lambda v: np.c_[0.8 * _newest_differences(v)[:, :1], np.zeros((len(v), 2))], seed=1)
    val = _windows(lambda v: np.c_[0.8 * _newest_differences(v)[:, :1], np.zeros((len(v), 2))], seed=2)
    test = _windows(lambda v: np.c_[0.3 * _newest_differences(v)[:, :1], np.zeros((len(v), 2))], seed=3)
    r = score_fold(train, val, test)
    noise = 0.002 * np.sqrt(3)
    for family in ("linear filter", "cross-axis filter"):
        other = r[family]["fitted on the other regimes"]
        assert other == pytest.approx(0.5 * 0.05, rel=0.15)  # 0.5 × the differences' std
        assert r[family]["same regime, cross-fitted"] == pytest.approx(noise, rel=0.15)
        assert r[family]["fitted on the test windows"] <= r[family]["same regime, cross-fitted"]
    assert r["windows"] == len(test)
