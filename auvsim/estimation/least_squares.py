"""The two reference estimators: the zero predictor and the paper's least-squares baseline.

Least squares fits a straight line to each of the three body-frame DVL
velocity components over the last N valid samples (stamps in s, velocities in
m/s, body FRD) and returns the slopes as the acceleration (m/s²). Both follow
the interface of auvsim.estimation.interface.
"""

from __future__ import annotations

import numpy as np


class ZeroPredictor:
    """Always predicts zero acceleration."""

    name = "zero"
    window = 1

    def fit(self, X, t, valid, y):
        return self

    def predict(self, X, t, valid):
        return np.zeros((len(X), 3)), np.ones(len(X), bool)


def ls_slope(v: np.ndarray, t: np.ndarray, valid: np.ndarray):
    """Least-squares slope of v = v0 + a·Δ per window and axis (Klein et al.).

    v [M, N, 3], t [M, N], valid [M, N]. With Δ_i = t_i − t_0 over the n valid
    samples: a = (n·ΣvΔ − ΣΔ·Σv) / (n·ΣΔ² − (ΣΔ)²). Windows with fewer than two
    valid samples (or coincident stamps) give NaN and available = False.
    """
    w = valid.astype(float)
    d = (t - t[:, :1]) * w
    n = w.sum(1)
    vs = np.where(valid[..., None], v, 0.0)
    s_d, s_dd = d.sum(1), (d * d).sum(1)
    s_v = vs.sum(1)
    s_vd = (vs * d[..., None]).sum(1)
    den = n * s_dd - s_d * s_d
    ok = (n >= 2) & (den > 1e-12 * np.maximum(1.0, s_dd))
    with np.errstate(invalid="ignore", divide="ignore"):
        a = (n[:, None] * s_vd - s_d[:, None] * s_v) / den[:, None]
    a[~ok] = np.nan
    return a, ok


class LeastSquares:
    """The model-based baseline: slope of a straight-line fit to the last `window` DVL velocities.

    Policy for invalid samples: fit on the valid ones; abstain with fewer than two."""

    def __init__(self, window: int = 4):
        if window < 2:
            raise ValueError(f"least squares needs a window of at least 2, got {window}")
        self.window = int(window)
        self.name = f"ls{self.window}"

    def fit(self, X, t, valid, y):
        return self

    def predict(self, X, t, valid):
        n = self.window
        return ls_slope(X[:, -n:], t[:, -n:], valid[:, -n:])


def select_ls_window(X, t, valid, y, candidates=range(2, 11)) -> LeastSquares:
    """The LeastSquares whose window gives the lowest vector RMSE on (X, y) (a training split)."""
    best, best_rmse = None, np.inf
    for n in candidates:
        if n > X.shape[1]:
            break
        a, ok = LeastSquares(n).predict(X, t, valid)
        if ok.sum() == 0:
            continue
        rmse = np.sqrt(np.mean(np.sum((a[ok] - y[ok]) ** 2, axis=1)))
        if rmse < best_rmse:
            best, best_rmse = LeastSquares(n), rmse
    if best is None:
        raise ValueError("no least-squares window could be evaluated on these windows")
    return best
