"""Hybrid estimator: a linear core plus a learned correction that cannot collapse.

    a = a_core + α · g(amplitude) · b · tanh(c / b)

a_core is the core's estimate: the least-squares slope of the last N DVL velocities
(estimators.LeastSquares; checkpoints whose hybrid entry holds `ls_window`) or a fitted
linear prediction filter (estimation.linear_filter; entries holding `core`), c the
CNN-LSTM's estimate of the residual (label − a_core) it was trained on, b a per-axis
bound (a multiple of the training residual's standard deviation), and g a gate that is 1
while the window's dynamic amplitude lies within the training range and falls linearly to 0
at `gate_factor` times its edge, and α the share of the correction kept per axis, in [0, 1],
fitted on validation windows after training (fit_scale; with groups, the least share over them,
what training does per validation trajectory; 1 in checkpoints from before it). The
window amplitude is the RMS of the finite-difference accelerations of its valid samples (m/s²):
it grows with the accelerations the window holds (and with noise). Outside the training range the correction therefore fades and the estimate
falls back to its core, which is linear and follows large accelerations, instead of to
the network's saturated output (near zero). `gate_axes` "all" (the default): one amplitude
over the three axes and one edge; "each": an amplitude and an edge per axis, so that a regime
whose heave exceeds the training data's leaves surge and sway corrected. On the regime folds'
checkpoints the per-axis gate scored level or worse in 14 of 16 cases (docs/gate_check.md), so
it is not the default.
Frames and units: body FRD, m/s², like every estimator here.
"""

from __future__ import annotations

import numpy as np

from auvsim.estimation.amplitude import window_amplitude
from auvsim.estimation.cnn_lstm import CNNLSTMEstimator
from auvsim.estimation.least_squares import LeastSquares
from auvsim.estimation.linear_filter import LinearFilter

#: the correction bound b, in standard deviations of the training residual per axis
BOUND_SIGMAS = 3.0
#: the gate reaches 0 at this multiple of the training amplitude's edge (its 99th percentile)
GATE_FACTOR = 1.5
EDGE_PERCENTILE = 99.0


#: fewest usable windows of a group for HybridEstimator.fit_scale(groups=...) to fit its own share
MIN_GROUP_WINDOWS = 20


def _share(c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Per axis the least-squares share α = Σ c r / Σ c² of corrections c [M, 3] that best fits the
    residuals r [M, 3], clipped to [0, 1] (0 where the corrections are all zero)."""
    den = (c**2).sum(0)
    return np.clip(np.where(den > 0, (c * r).sum(0) / np.where(den > 0, den, 1.0), 0.0), 0.0, 1.0)


def make_core(core):
    """The hybrid's core: an int N is LeastSquares(N); a LinearFilter is used as it is."""
    if isinstance(core, LinearFilter | LeastSquares):
        return core
    if isinstance(core, int | np.integer) and not isinstance(core, bool):
        return LeastSquares(int(core))
    raise ValueError(f"hybrid core must be a least-squares window (int >= 2) or a LinearFilter, got {core!r}")


class HybridEstimator:
    """A linear core (least squares of window N, or a linear filter) plus a bounded, gated CNN-LSTM
    correction (see module doc)."""

    def __init__(
        self,
        core,
        correction: CNNLSTMEstimator,
        bound: np.ndarray,
        amp_edge,
        gate_factor: float = GATE_FACTOR,
        name: str = "hybrid",
        gate_axes: str = "all",
        scale=(1.0, 1.0, 1.0),
    ):
        self.core = make_core(core)
        self.correction = correction
        self.bound = np.asarray(bound, float)
        self.amp_edge = np.asarray(amp_edge, float)
        self.gate_factor = float(gate_factor)
        self.gate_axes = gate_axes
        self.scale = np.asarray(scale, float)
        self.window = max(self.core.window, correction.window)
        self.name = name
        edge_shape = (3,) if gate_axes == "each" else ()
        finite = np.isfinite([*self.bound.ravel(), *self.amp_edge.ravel(), self.gate_factor]).all()
        if (
            gate_axes not in ("each", "all")
            or not finite
            or self.bound.shape != (3,)
            or self.amp_edge.shape != edge_shape
            or not np.all(self.bound > 0)
            or not np.all(self.amp_edge > 0)
            or self.gate_factor <= 1
            or self.scale.shape != (3,)
            or not np.all((self.scale >= 0) & (self.scale <= 1))
        ):
            raise ValueError(
                "hybrid: need gate_axes 'each' (an edge per axis) or 'all' (one edge), finite bound > 0 per axis, "
                "amp_edge > 0, gate_factor > 1, a scale in [0, 1] per axis; got "
                f"{gate_axes!r}, {self.bound}, {self.amp_edge}, {self.gate_factor}, {self.scale}"
            )

    def gate(self, X, t, valid) -> np.ndarray:
        """The gate [M, 3] of each window and axis (the same on the three axes for gate_axes "all")."""
        amp = window_amplitude(X, t, valid, self.window, per_axis=self.gate_axes == "each")
        g = (self.gate_factor * self.amp_edge - amp) / ((self.gate_factor - 1) * self.amp_edge)
        g = np.clip(np.nan_to_num(g, nan=0.0), 0.0, 1.0)
        return g if g.ndim == 2 else np.repeat(g[:, None], 3, axis=1)

    def terms(self, X, t, valid):
        """(a_core [M, 3], the gated, bounded correction before `scale` [M, 3], ok [M])."""
        a, ok = self.core.predict(X, t, valid)
        c, ok_c = self.correction.predict(X, t, valid)
        corr = self.bound * np.tanh(np.where(ok_c[:, None], c, 0.0) / self.bound)
        return a, self.gate(X, t, valid) * corr, ok

    def predict(self, X, t, valid):
        a, corr, ok = self.terms(X, t, valid)
        return np.where(ok[:, None], a + self.scale * corr, np.nan), ok

    def fit_scale(self, X, t, valid, y, groups=None) -> np.ndarray:
        """Per axis the share α in [0, 1] of the correction that minimises the squared error on these
        windows (validation windows: α = Σ c (y − a_core) / Σ c², clipped), kept in `scale`. An axis
        whose correction does not help there falls back to the core. groups [M] (e.g. the windows'
        trajectory ids): α per group, and per axis the least of them (groups of at least
        MIN_GROUP_WINDOWS usable windows; pooled where none has that many): the share that every
        group supports, not only their pool."""
        a, corr, ok = self.terms(X, t, valid)
        ok = ok & np.isfinite(y).all(1)
        c, r = corr[ok], (y - a)[ok]
        alpha = _share(c, r)
        if groups is not None:
            g = np.asarray(groups)[ok]
            each = [_share(c[g == k], r[g == k]) for k in np.unique(g) if (g == k).sum() >= MIN_GROUP_WINDOWS]
            if each:
                alpha = np.min(each, axis=0)
        self.scale = alpha
        return self.scale

    # ------------------------------------------------------------ training data
    @staticmethod
    def residual_targets(core, X, t, valid, y):
        """(residual y − a_core [M, 3], usable [M]) for training the correction (core: make_core)."""
        a, ok = make_core(core).predict(X, t, valid)
        return np.where(ok[:, None], y - a, np.nan), ok & np.isfinite(y).all(1)

    @classmethod
    def calibrate(cls, core, correction: CNNLSTMEstimator, X, t, valid, y, **kw) -> "HybridEstimator":
        """Bound and gate from training windows: b = BOUND_SIGMAS × std of the residual per axis,
        the amplitude edge = its EDGE_PERCENTILE-th percentile over the training windows (with
        gate_axes="each", per axis)."""
        core = make_core(core)
        r, ok = cls.residual_targets(core, X, t, valid, y)
        bound = BOUND_SIGMAS * np.std(r[ok], axis=0)
        each = kw.get("gate_axes", "all") == "each"
        amp = window_amplitude(X, t, valid, max(core.window, correction.window), per_axis=each)
        edge = np.nanpercentile(amp[ok], EDGE_PERCENTILE, axis=0)
        return cls(core, correction, np.maximum(bound, 1e-6), np.maximum(edge, 1e-9), **kw)

    def hybrid_state(self) -> dict:
        core = {"ls_window": self.core.window} if isinstance(self.core, LeastSquares) else {"core": self.core.state()}
        return {
            **core,
            "bound": self.bound.tolist(),
            "amp_edge": self.amp_edge.tolist(),
            "gate_factor": self.gate_factor,
            "gate_axes": self.gate_axes,
            "scale": self.scale.tolist(),
        }

    def save(self, path, **extra):
        """One checkpoint: the correction CNN-LSTM plus a 'hybrid' entry (load_estimator reads it)."""
        self.correction.save(path, hybrid=self.hybrid_state(), **extra)

    @classmethod
    def from_checkpoint(cls, correction: CNNLSTMEstimator) -> "HybridEstimator":
        h = correction.checkpoint["hybrid"]
        need = {"bound", "amp_edge", "gate_factor"}
        if not isinstance(h, dict) or not need <= set(h) or ("ls_window" in h) == ("core" in h):
            raise ValueError(
                f"checkpoint {correction.name!r}: 'hybrid' must hold one of ls_window or core, and bound, amp_edge, "
                "gate_factor"
            )
        if "ls_window" in h and (not isinstance(h["ls_window"], int) or h["ls_window"] < 2):
            raise ValueError(f"checkpoint {correction.name!r}: hybrid ls_window must be an integer >= 2")
        try:
            core = h["ls_window"] if "ls_window" in h else LinearFilter.from_state(h["core"], "hybrid core")
            est = cls(
                core,
                correction,
                h["bound"],
                h["amp_edge"],
                h["gate_factor"],
                name=correction.name,
                gate_axes=h.get("gate_axes", "all"),  # checkpoints before gate_axes existed: one edge
                scale=h.get("scale", (1.0, 1.0, 1.0)),  # before scale existed: the whole correction
            )
        except (TypeError, ValueError) as exc:
            raise ValueError(f"checkpoint {correction.name!r}: bad hybrid entry ({exc})") from None
        est.checkpoint = correction.checkpoint
        return est
