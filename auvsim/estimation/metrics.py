"""How estimates are scored (m/s², body FRD), the same everywhere: evaluation, stress tests, experiments."""

from __future__ import annotations

import numpy as np


def metrics(a: np.ndarray, ok: np.ndarray, y: np.ndarray) -> dict:
    """Scores of estimates a [M, 3] against labels y [M, 3] over the windows where ok [M] (an estimate was
    given): vector RMSE √(mean ‖a − y‖²), per-axis RMSE, per-axis bias mean(a − y), per-axis Pearson
    correlation (NaN for a constant estimate such as the zero predictor), availability (share of
    windows with an estimate) and the number of estimates. NaN where there is no estimate at all."""
    e = a[ok] - y[ok]
    corr = [float("nan")] * 3
    if ok.sum() > 1:
        for i in range(3):
            if np.std(a[ok, i]) > 0 and np.std(y[ok, i]) > 0:
                corr[i] = float(np.corrcoef(a[ok, i], y[ok, i])[0, 1])
    some = bool(ok.any())
    return {
        "rmse": float(np.sqrt(np.mean(np.sum(e**2, axis=1)))) if some else float("nan"),
        "rmse_xyz": np.sqrt(np.mean(e**2, axis=0)).tolist() if some else [float("nan")] * 3,
        "bias_xyz": np.mean(e, axis=0).tolist() if some else [float("nan")] * 3,
        "corr_xyz": corr,
        "availability": float(ok.mean()),
        "windows": int(ok.sum()),
    }


def rmse(a: np.ndarray, ok: np.ndarray, y: np.ndarray, select=None) -> float:
    """Vector RMSE over the windows with an estimate (and in `select`, if given); NaN if there are none."""
    sel = ok if select is None else ok & select
    return float(np.sqrt(np.mean(np.sum((a[sel] - y[sel]) ** 2, axis=1)))) if sel.any() else float("nan")
