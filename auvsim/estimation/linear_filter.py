"""A linear prediction filter: least squares with its gains and lags fitted to the labels.

    a_k(t) = c_k + Σ_{j=0}^{n−1} w_{k,j} · d_k(t − j),   d(t − j) = (v_{t−j} − v_{t−j−1}) / (t_{t−j} − t_{t−j−1})

per body axis k (FRD): d are the finite-difference accelerations between consecutive DVL
samples (m/s²), w dimensionless gains (newest lag first), c an offset (m/s²). It reads the last
n + 1 samples. With n = 1, w = 1 and c = 0 it is the two-sample least-squares slope; fitted,
its gains absorb what unit-gain least squares cannot: the noise (a gain below 1 where the
differences are mostly noise), a velocity that moves faster on the DVL than in the labels
(sway under yaw, measured at Snapir: gain 0.42), and the label's timing (a central difference
needs the next sample, which lags extrapolate). Where a sample of its n + 1 is missing (invalid,
or a stamp repeated), each difference that lacks one of its two samples is replaced by the
least-squares slope of the valid ones (`imputed_differences`): on a constant acceleration it
answers as with every sample. It answers where its newest sample is valid and least squares over
its samples can (two valid samples with distinct stamps); otherwise it abstains, rather than
extrapolate stale samples into an outage.

Fitting (`fit_linear_filter`): ridge regression per axis on training windows, the penalty
λ·mean(d²)·M·‖w − w₀‖² (the offset free), with (n, λ) chosen by the lowest vector RMSE on
validation windows, never on test data. Pre-trained then fine-tuned: w₀ is the pre-trained
filter's gains (its lags kept), so a large λ keeps the pre-trained filter and λ = 0 is a
fit to the new data alone; validation decides. Fit on windows without noise augmentation:
added input noise biases the gains towards zero (errors in the variables).
Saved as JSON (`save`/`load`): plain numbers, nothing to run.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from auvsim.estimation.least_squares import ls_slope

#: lags tried when fitting without a prior
LAGS = (1, 2, 3, 4, 6, 8)
#: ridge weights tried, relative to the features' mean square (0: ordinary least squares)
RIDGES = (0.0, 0.01, 0.1, 1.0, 10.0)
FORMAT = "auvsim linear filter 1"


def differences(X: np.ndarray, t: np.ndarray, valid: np.ndarray, n: int):
    """(d [M, n, 3] finite-difference accelerations of the last n + 1 samples, newest first, m/s²;
    ok [M]: all n + 1 samples valid and increasing stamps)."""
    X, t, valid = X[:, -n - 1 :], t[:, -n - 1 :], valid[:, -n - 1 :]
    dt = np.diff(t, axis=1)
    ok = valid.all(1) & (dt > 0).all(1) & np.isfinite(np.where(valid[..., None], X, 0.0)).all((1, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.diff(X, axis=1) / dt[..., None]
    return np.where(ok[:, None, None], d, 0.0)[:, ::-1], ok


def imputed_differences(X: np.ndarray, t: np.ndarray, valid: np.ndarray, n: int):
    """(d [M, n, 3] as `differences` (body FRD, m/s², newest first), each difference that lacks one
    of its two samples (invalid, non-finite or a repeated stamp) replaced by the least-squares slope
    of the valid samples among the last n + 1 (least_squares.ls_slope); ok [M]: that slope exists
    where one is needed, and the newest sample is valid). X [M, N, 3] DVL velocities (body FRD,
    m/s), t [M, N] stamps (s)."""
    X, t, valid = X[:, -n - 1 :], t[:, -n - 1 :], valid[:, -n - 1 :]
    valid = valid & np.isfinite(X).all(2)
    slope, has_slope = ls_slope(X, t, valid)
    dt = np.diff(t, axis=1)
    pair = valid[:, 1:] & valid[:, :-1] & (dt > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.diff(np.where(valid[..., None], X, 0.0), axis=1) / dt[..., None]
    d = np.where(pair[..., None], d, slope[:, None, :])
    ok = (pair.all(1) | has_slope) & valid[:, -1]  # not past its newest sample: that would be stale
    d[~ok] = 0.0
    return d[:, ::-1], ok  # newest first


class LinearFilter:
    """The filter of the module doc: gains [3, n] (newest lag first) and offset [3] (m/s²)."""

    def __init__(self, gains, offset=None, name: str = "linear filter"):
        g = np.asarray(gains, dtype=float)
        c = np.zeros(3) if offset is None else np.asarray(offset, dtype=float)
        if g.ndim != 2 or g.shape[0] != 3 or g.shape[1] < 1 or c.shape != (3,):
            raise ValueError(f"linear filter: gains must be [3, n >= 1] and offset [3], got {g.shape} and {c.shape}")
        if not (np.isfinite(g).all() and np.isfinite(c).all()):
            raise ValueError("linear filter: gains and offset must be finite")
        self.gains, self.offset = g, c
        self.lags = g.shape[1]
        self.window = self.lags + 1
        self.name = name

    def predict(self, X, t, valid):
        d, ok = differences(X, t, valid, self.lags)
        gap = ~ok
        if gap.any():  # windows with a sample missing: the missing differences from the slope
            d[gap], ok[gap] = imputed_differences(X[gap], t[gap], valid[gap], self.lags)
        a = self.offset + np.einsum("mjk,kj->mk", d, self.gains)
        return np.where(ok[:, None], a, np.nan), ok

    # ------------------------------------------------------------ files
    def state(self) -> dict:
        return {"format": FORMAT, "gains": self.gains.tolist(), "offset": self.offset.tolist(), "name": self.name}

    def save(self, path, **extra) -> None:
        Path(path).write_text(json.dumps({**self.state(), **extra}, indent=2))

    @classmethod
    def from_state(cls, s, source: str = "linear filter") -> "LinearFilter":
        if not isinstance(s, dict) or s.get("format") != FORMAT:
            raise ValueError(f"{source}: not a linear filter (needs 'format': {FORMAT!r})")
        try:
            return cls(s["gains"], s["offset"], name=str(s.get("name", "linear filter")))
        except KeyError as exc:
            raise ValueError(f"{source}: missing {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{source}: {exc}") from None

    @classmethod
    def load(cls, path) -> "LinearFilter":
        """A filter from its JSON file (plain numbers only), refused by name when malformed."""
        if not Path(path).is_file():
            raise FileNotFoundError(f"linear filter {path} does not exist")
        try:
            s = json.loads(Path(path).read_text())
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path}: not a linear filter file ({exc})") from None
        est = cls.from_state(s, str(path))
        est.checkpoint = s
        return est


def ridge_solve(A: np.ndarray, y: np.ndarray, penalty: np.ndarray, w0: np.ndarray | None = None) -> np.ndarray:
    """Weights w [p] minimising ‖A w − y‖² + Σ_i penalty_i (w_i − w0_i)² (A [M, p], y [M],
    penalty [p] ≥ 0; w0 [p], default 0)."""
    R = np.diag(penalty)
    w0 = np.zeros(len(penalty)) if w0 is None else w0
    return np.linalg.lstsq(A.T @ A + R, A.T @ y + R @ w0, rcond=None)[0]


def _ridge(d: np.ndarray, y: np.ndarray, lam: float, prior: np.ndarray | None):
    """Per-axis ridge fit of y [M, 3] on d [M, n, 3]: (gains [3, n], offset [3])."""
    m, n, _ = d.shape
    gains, offset = np.zeros((3, n)), np.zeros(3)
    for k in range(3):
        A = np.c_[np.ones(m), d[:, :, k]]
        w0 = None if prior is None else np.r_[0.0, prior[k]]
        penalty = lam * max(float(np.mean(d[:, :, k] ** 2)), 1e-12) * m * np.r_[0.0, np.ones(n)]
        w = ridge_solve(A, y[:, k], penalty, w0)
        offset[k], gains[k] = w[0], w[1:]
    return gains, offset


def fit_linear_filter(train, val, prior: LinearFilter | None = None, lags=LAGS, ridges=RIDGES, name=None):
    """The filter of the lowest validation RMSE over lags × ridges (Windows train/val; with a prior,
    its lags only and the ridge pulling towards its gains). Returns (filter, choice): choice
    {"lags", "ridge", "val_rmse", "table": [[lags, ridge, val_rmse], ...]}."""
    lag_set = (prior.lags,) if prior is not None else tuple(n for n in lags if n + 1 <= train.X.shape[1])
    if not lag_set:
        raise ValueError(f"linear filter: windows of {train.X.shape[1]} samples hold none of the lags {tuple(lags)}")
    best, table = None, []
    for n in lag_set:
        d, ok = differences(train.X, train.t, train.valid, n)
        dv, okv = differences(val.X, val.t, val.valid, n)
        ok &= np.isfinite(train.y).all(1)
        okv &= np.isfinite(val.y).all(1)
        if ok.sum() <= n + 1 or not okv.any():
            continue
        for lam in ridges:
            g, c = _ridge(d[ok], train.y[ok], lam, None if prior is None else prior.gains)
            f = LinearFilter(g, c)
            a, _ = f.predict(val.X[okv], val.t[okv], val.valid[okv])
            rmse = float(np.sqrt(np.mean(np.sum((a - val.y[okv]) ** 2, axis=1))))
            table.append([n, lam, rmse])
            if best is None or rmse < best[0]:
                best = (rmse, f, n, lam)
    if best is None:
        raise ValueError("linear filter: too few valid training or validation windows to fit any lag")
    rmse, f, n, lam = best
    f.name = name or f.name
    return f, {"lags": n, "ridge": lam, "val_rmse": rmse, "table": table}
