"""The linear prediction filter (auvsim/estimation/linear_filter.py): its closed forms, its fit, its
file, and the hybrid built on it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from auvsim.data.windows import Windows
from auvsim.estimation.cnn_lstm import CNNLSTMConfig, CNNLSTMEstimator
from auvsim.estimation.hybrid import HybridEstimator
from auvsim.estimation.interface import load_estimator
from auvsim.estimation.least_squares import LeastSquares
from auvsim.estimation.linear_filter import LinearFilter, differences, fit_linear_filter


def _random_windows(m=300, n=10, seed=0, dt=1.0):
    rng = np.random.default_rng(seed)
    t = rng.uniform(0, 100, (m, 1)) + dt * np.arange(n)[None, :]
    X = np.cumsum(rng.normal(0, 0.05, (m, n, 3)), axis=1) + [1.5, 0.0, 0.0]
    return X, t, np.ones((m, n), bool)


def _split(X, t, v, y):
    m = len(X)
    return Windows(X, t, v, y, np.zeros(m, int), np.arange(m))


def test_one_unit_lag_is_the_two_sample_slope():
    X, t, v = _random_windows(dt=0.8)
    a, ok = LinearFilter(np.ones((3, 1))).predict(X, t, v)
    b, ok_b = LeastSquares(2).predict(X, t, v)
    assert ok.all() and ok_b.all()
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_prediction_by_hand():
    X = np.zeros((1, 4, 3))
    X[0, :, 1] = [0.0, 0.1, 0.1, 0.4]  # sway differences 0.1, 0, 0.3 m/s over 1 s steps, newest last
    t = np.array([[0.0, 1.0, 2.0, 3.0]])
    gains = np.zeros((3, 3))
    gains[1] = [0.5, 2.0, -1.0]  # newest lag first: 0.5·0.3 + 2·0 − 1·0.1
    f = LinearFilter(gains, offset=[0.0, 0.01, 0.0])
    a, ok = f.predict(X, t, np.ones((1, 4), bool))
    assert ok[0] and a[0] == pytest.approx([0.0, 0.15 - 0.1 + 0.01, 0.0])
    assert f.window == 4


def test_a_missing_sample_is_bridged_by_the_slope_of_the_valid_ones():
    """A difference that lacks a sample takes the least-squares slope of the valid samples (np.polyfit
    here, as an independent computation); the other differences are kept."""
    X = np.zeros((1, 4, 3))
    X[0, :, 1] = [0.0, 0.1, 9.9, 0.4]  # the third sample is invalid (its value must not matter)
    t = np.array([[0.0, 1.0, 2.0, 3.0]])
    v = np.array([[True, True, False, True]])
    gains = np.zeros((3, 3))
    gains[1] = [0.5, 2.0, -1.0]  # newest lag first: the two newest differences lack a sample
    slope = np.polyfit([0.0, 1.0, 3.0], [0.0, 0.1, 0.4], 1)[0]
    a, ok = LinearFilter(gains, offset=[0.0, 0.01, 0.0]).predict(X, t, v)
    assert ok[0] and a[0] == pytest.approx([0.0, (0.5 + 2.0) * slope - 1.0 * 0.1 + 0.01, 0.0], abs=1e-12)


def test_on_a_constant_acceleration_missing_samples_change_nothing():
    """v = v0 + a·t: every difference and the slope are a, so with any samples missing (two valid left)
    the filter answers c + a·Σw, as with all of them; a repeated stamp counts as missing."""
    rng = np.random.default_rng(3)
    acc = np.array([0.05, -0.02, 0.01])
    t = np.tile(np.arange(6.0), (200, 1)) + rng.uniform(-0.1, 0.1, (200, 6))
    t.sort(axis=1)
    X = 1.0 + acc * t[..., None]
    f = LinearFilter(rng.normal(0, 1, (3, 5)), offset=[0.01, 0.0, -0.01])
    full, ok_full = f.predict(X, t, np.ones(t.shape, bool))
    assert ok_full.all()
    valid = rng.random(t.shape) > 0.4
    valid[:, -1] = True  # the newest sample there (test_no_answer_past_the_newest_sample)
    keep = valid.sum(1) >= 2
    t2 = t.copy()
    t2[:20, -1] = t2[:20, -2]  # repeated stamps on 20 windows (the samples on the same line)
    a, ok = f.predict(1.0 + acc * t2[..., None], t2, valid)
    np.testing.assert_allclose(a[ok], full[ok], rtol=1e-9, atol=1e-12)
    assert ok[keep & (np.arange(200) >= 20)].all()


def test_no_answer_past_the_newest_sample():
    """With its newest sample missing (as inside an outage) the filter abstains, however many older
    samples are there: it does not extrapolate stale ones."""
    X, t, v = _random_windows(m=2)
    v[0, -1] = False
    v[1, -2] = False  # a gap before the newest: bridged
    a, ok = LinearFilter(np.ones((3, 4))).predict(X, t, v)
    assert ok.tolist() == [False, True] and np.isnan(a[0]).all() and np.isfinite(a[1]).all()


def test_fewer_than_two_valid_samples_abstain():
    X, t, v = _random_windows(m=3)
    v[0, -3:] = False  # the filter's 3 samples: none valid
    v[1, -3:] = [False, False, True]  # one valid
    t[2, -1] = t[2, -2]
    v[2, -3] = False  # two valid, but with one stamp: no slope
    a, ok = LinearFilter(np.ones((3, 2))).predict(X, t, v)
    assert ok.tolist() == [False, False, False] and np.isnan(a).all()
    X, t, v = _random_windows(m=1)
    v[0, 0] = False  # outside the filter's 3 samples: the plain filter
    b, ok = LinearFilter(np.ones((3, 2))).predict(X, t, v)
    d, _ = differences(X, t, np.ones_like(v), 2)
    assert ok[0] and b[0] == pytest.approx(d[0].sum(0))


def test_the_fit_recovers_known_gains_and_picks_their_lags():
    X, t, v = _random_windows(m=2000, seed=1)
    true = np.array([[0.9, -0.2], [0.4, 0.3], [0.6, 0.0]])
    d, _ = differences(X, t, v, 2)
    rng = np.random.default_rng(2)
    y = np.einsum("mjk,kj->mk", d, true) + [0.01, -0.02, 0.0] + rng.normal(0, 0.002, (len(X), 3))
    tr, va = _split(X[:1500], t[:1500], v[:1500], y[:1500]), _split(X[1500:], t[1500:], v[1500:], y[1500:])
    f, choice = fit_linear_filter(tr, va, lags=(1, 2, 3), ridges=(0.0, 1.0))
    assert choice["lags"] in (2, 3) and choice["ridge"] == 0.0
    np.testing.assert_allclose(f.gains[:, :2], true, atol=0.01)
    np.testing.assert_allclose(f.offset, [0.01, -0.02, 0.0], atol=0.001)
    # a prior with a heavy ridge keeps the prior's gains; its lags are kept whatever the data
    prior = LinearFilter(np.full((3, 2), 0.25))
    g, _ = fit_linear_filter(tr, va, prior=prior, ridges=(1e6,))
    np.testing.assert_allclose(g.gains, prior.gains, atol=1e-3)
    g0, c0 = fit_linear_filter(tr, va, prior=prior, ridges=(0.0, 1e6))
    assert c0["ridge"] == 0.0 and np.allclose(g0.gains, true, atol=0.01)  # validation prefers the data


def test_file_round_trip_and_refusals(tmp_path):
    f = LinearFilter(np.arange(6.0).reshape(3, 2) / 10, offset=[0.1, 0.2, 0.3], name="mine")
    f.save(tmp_path / "f.json", label="vdot_b")
    back = load_estimator(str(tmp_path / "f.json"))
    assert isinstance(back, LinearFilter) and back.name == "mine" and back.checkpoint["label"] == "vdot_b"
    np.testing.assert_array_equal(back.gains, f.gains)
    good = json.loads((tmp_path / "f.json").read_text())
    bad = {
        "format": ({**good, "format": "pickle"}, "not a linear filter"),
        "shape": ({**good, "gains": [[1.0], [1.0]]}, "gains must be"),
        "nan": ({**good, "offset": [0, "nan", 0]}, "finite"),
        "missing": ({k: v for k, v in good.items() if k != "offset"}, "missing 'offset'"),
    }
    for name, (content, message) in bad.items():
        p = tmp_path / f"{name}.json"
        p.write_text(json.dumps(content))
        with pytest.raises(ValueError, match=message):
            load_estimator(str(p))
    (tmp_path / "text.json").write_text("{not json")
    with pytest.raises(ValueError, match="not a linear filter file"):
        load_estimator(str(tmp_path / "text.json"))


def test_a_hybrid_on_a_linear_filter_adds_its_correction_and_round_trips(tmp_path):
    X, t, v = _random_windows(m=200)
    core = LinearFilter(np.array([[0.5, 0.1], [0.4, 0.0], [0.6, 0.2]]), offset=[0.0, 0.001, 0.0])
    y = core.predict(X, t, v)[0] + 0.01
    cnn = CNNLSTMEstimator(CNNLSTMConfig(window=10), name="corr", seed=0)
    cnn.set_normalisation(X, v, y - core.predict(X, t, v)[0])
    h = HybridEstimator.calibrate(core, cnn, X, t, v, y)
    a, ok = h.predict(X, t, v)
    c, _ = cnn.predict(X, t, v)
    expect = core.predict(X, t, v)[0] + h.gate(X, t, v) * h.bound * np.tanh(c / h.bound)
    assert ok.all()
    np.testing.assert_allclose(a, expect, rtol=0, atol=1e-12)
    h.save(tmp_path / "h.pt", label="vdot_b")
    back = load_estimator(str(tmp_path / "h.pt"))
    assert isinstance(back.core, LinearFilter)
    np.testing.assert_allclose(back.predict(X, t, v)[0], a, rtol=0, atol=1e-9)
