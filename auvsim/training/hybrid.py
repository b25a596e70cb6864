"""Training the hybrid estimator (auvsim.estimation.hybrid): the correction network learns the residual
label − a_core (m/s², body FRD) of its core (least squares of a window, or a fitted linear filter),
then bound and gate are calibrated on the training windows, and the share of the correction kept per
axis (HybridEstimator.fit_scale) on the validation windows: by default the least of the shares that
each validation trajectory supports (SCALE_BY)."""

from __future__ import annotations

from auvsim.data.windows import Windows
from auvsim.estimation.cnn_lstm import CNNLSTMConfig, CNNLSTMEstimator
from auvsim.estimation.hybrid import HybridEstimator

from .loop import FINETUNE_LRS, fit_best_lr


def residual_split(s: Windows, core) -> Windows:
    """The windows of s with the label replaced by the core's residual y − a_core (core: an int
    least-squares window or a LinearFilter)."""
    r, ok = HybridEstimator.residual_targets(core, s.X, s.t, s.valid, s.y)
    return Windows(s.X[ok], s.t[ok], s.valid[ok], r[ok], s.tid[ok], s.ping[ok])


#: how fit_hybrid fits the correction's share per axis on the validation windows: "trajectory", the
#: least of the shares fitted on each validation trajectory alone (the share every trajectory's
#: held-out end supports), or "pool", the one share of all of them. On the leave-one-regime-out
#: folds (docs/gate_check.md) the pooled share left the fine-tuned hybrid up to 14 % behind its
#: core on a regime it had not seen, the least share within 2 % of it on every fold (at the cost
#: of most of its gain on regimes it had seen: the share is near 0 for the fine-tuned hybrid)
SCALE_BY = ("trajectory", "pool")


def fit_hybrid(
    tr: Windows,
    va: Windows,
    core,
    seed: int,
    epochs: int,
    init=None,
    window: int = 10,
    name: str = "hybrid",
    scale_by: str = "trajectory",
) -> HybridEstimator:
    """Train the correction on residuals (from scratch at lr 1e-3, or from the checkpoint `init`
    with the learning rate chosen by validation loss), calibrate bound and gate on `tr` and the
    correction's share per axis on `va` (scale_by: SCALE_BY)."""
    if scale_by not in SCALE_BY:
        raise ValueError(f"scale_by {scale_by!r}: one of {', '.join(SCALE_BY)}")
    rtr, rva = residual_split(tr, core), residual_split(va, core)

    def make():
        est = (
            CNNLSTMEstimator(CNNLSTMConfig(window=window), name=name, seed=seed)
            if init is None
            else CNNLSTMEstimator.load(init)
        )
        est.name = name
        return est

    est, lr, h = fit_best_lr(make, rtr, rva, seed, epochs, lrs=(1e-3,) if init is None else FINETUNE_LRS)
    hyb = HybridEstimator.calibrate(core, est, tr.X, tr.t, tr.valid, tr.y)
    # per axis, how much of the correction the validation windows keep
    hyb.fit_scale(va.X, va.t, va.valid, va.y, groups=va.tid if scale_by == "trajectory" else None)
    hyb.name = name
    hyb.lr, hyb.history = lr, h
    return hyb
