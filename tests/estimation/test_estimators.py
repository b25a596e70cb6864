"""Estimators: least squares against numpy.polyfit, abstention, plug-ins, the CNN-LSTM and its checkpoint."""

import numpy as np
import pytest
import torch

from auvsim.estimation.cnn_lstm import CNNLSTM, CNNLSTMConfig, CNNLSTMEstimator
from auvsim.estimation.interface import load_estimator
from auvsim.estimation.least_squares import LeastSquares, ZeroPredictor, ls_slope, select_ls_window


def random_windows(M=200, N=6, seed=0, p_invalid=0.0):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.5, 1.5, (M, N)), axis=1)  # non-uniform stamps
    X = rng.normal(size=(M, N, 3))
    valid = rng.random((M, N)) >= p_invalid
    return X, t, valid


def test_least_squares_slope_equals_polyfit_on_valid_samples():
    X, t, valid = random_windows(p_invalid=0.3)
    valid[:4] = False
    valid[:2, 3] = True  # windows with one valid sample, and with none
    a, ok = ls_slope(X, t, valid)
    for m in range(len(X)):
        sel = valid[m]
        if sel.sum() < 2:
            assert not ok[m] and np.isnan(a[m]).all()  # abstains with fewer than two
            continue
        assert ok[m]
        for k in range(3):
            slope = np.polyfit(t[m, sel], X[m, sel, k], 1)[0]
            assert a[m, k] == pytest.approx(slope, rel=1e-9, abs=1e-12)
    assert (~ok).any() and ok.any()


def test_least_squares_uses_its_last_n_and_recovers_a_ramp():
    t = np.tile(np.arange(8.0), (5, 1))
    X = np.zeros((5, 8, 3))
    X[:, :, 0] = 0.3 * t
    X[:, :4, 0] = 99.0  # older samples outside the LS window must not matter
    a, ok = LeastSquares(4).predict(X, t, np.ones((5, 8), bool))
    np.testing.assert_allclose(a[:, 0], 0.3, rtol=1e-12)
    assert ok.all()
    with pytest.raises(ValueError):
        LeastSquares(1)


def test_select_ls_window_picks_the_lowest_rmse():
    X, t, valid = random_windows(N=10, seed=1)
    y = np.zeros((len(X), 3))
    best = select_ls_window(X, t, valid, y)
    rmse = {n: np.sqrt(np.mean(np.sum(LeastSquares(n).predict(X, t, valid)[0] ** 2, 1))) for n in range(2, 11)}
    assert best.window == min(rmse, key=rmse.get)


def test_zero_and_plugins():
    X, t, valid = random_windows()
    a, ok = ZeroPredictor().predict(X, t, valid)
    assert (a == 0).all() and ok.all()
    assert load_estimator("ls:3").window == 3 and load_estimator("zero").name == "zero"
    user = load_estimator("tests.helpers_estimator:LastDifference")
    a, ok = user.predict(X, t, valid)
    np.testing.assert_allclose(a, (X[:, -1] - X[:, -2]) / (t[:, -1] - t[:, -2])[:, None])
    with pytest.raises(ValueError, match="cannot import"):
        load_estimator("tests.nothing_here:Foo")
    with pytest.raises(ValueError, match="unknown estimator spec"):
        load_estimator("magic")
    with pytest.raises(FileNotFoundError):
        load_estimator("missing.pt")


USER_ESTIMATOR = """
import numpy as np

class Half:
    window = 2
    name = "half"

    def predict(self, X, t, valid):
        return 0.5 * (X[:, -1] - X[:, -2]), np.ones(len(X), bool)
"""


def test_a_users_estimator_from_a_file_or_the_current_directory(tmp_path, monkeypatch):
    """path/to/file.py:callable, and module:callable found as ./module.py when Python's own import
    does not find it (a console script does not put the current directory on sys.path)."""
    (tmp_path / "myest.py").write_text(USER_ESTIMATOR)
    X = np.zeros((1, 2, 3))
    X[0, 1] = [2.0, 4.0, 6.0]
    for spec in (f"{tmp_path / 'myest.py'}:Half", "myest:Half"):
        monkeypatch.chdir(tmp_path)
        monkeypatch.setattr("sys.path", [p for p in __import__("sys").path if p not in ("", str(tmp_path))])
        est = load_estimator(spec)
        assert est.name == "half" and np.allclose(est.predict(X, None, None)[0], [[1.0, 2.0, 3.0]])
    with pytest.raises(ValueError, match="cannot import estimator .*no file"):
        load_estimator(f"{tmp_path / 'absent.py'}:Half")
    with pytest.raises(ValueError, match="cannot import estimator 'myest:Nope'"):
        load_estimator("myest:Nope")


def test_cnn_lstm_architecture_is_the_papers():
    m = CNNLSTM(CNNLSTMConfig(window=10, filters=64))
    assert m.conv.kernel_size == (3,) and m.conv.in_channels == 3 and m.conv.out_channels == 64
    assert m.act.negative_slope == 0.01 and m.pool.kernel_size == 3
    assert m.lstm.num_layers == 2 and m.lstm.hidden_size == 32
    assert m.fc2.out_features == 3
    assert m(torch.zeros(7, 3, 10)).shape == (7, 3)
    with pytest.raises(ValueError):
        CNNLSTMConfig(window=2)


def test_checkpoint_round_trip_keeps_predictions_and_normalisation(tmp_path):
    X, t, valid = random_windows(N=10)
    y = np.random.default_rng(3).normal(size=(len(X), 3))
    est = CNNLSTMEstimator(CNNLSTMConfig())
    est.set_normalisation(X, valid, y)
    a1, ok1 = est.predict(X, t, valid)
    est.save(tmp_path / "m.pt", label="vdot_b")
    back = load_estimator(str(tmp_path / "m.pt"))
    a2, ok2 = back.predict(X, t, valid)
    np.testing.assert_array_equal(a1, a2)
    np.testing.assert_allclose(back.y_std, y.std(0))
    assert back.checkpoint["label"] == "vdot_b"
    # invalid samples make the unmasked model abstain explicitly
    valid[0, -1] = False
    a3, ok3 = back.predict(X, t, valid)
    assert not ok3[0] and np.isnan(a3[0]).all() and ok3[1:].all()


def test_freeze_front_freezes_conv_and_first_lstm_layer():
    m = CNNLSTM(CNNLSTMConfig())
    m.freeze_front()
    frozen = {n for n, p in m.named_parameters() if not p.requires_grad}
    assert frozen == {
        "conv.weight",
        "conv.bias",
        "lstm.weight_ih_l0",
        "lstm.weight_hh_l0",
        "lstm.bias_ih_l0",
        "lstm.bias_hh_l0",
    }
