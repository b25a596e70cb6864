"""Evaluation on identical windows: zero predictor, least squares and any models, one table.

All estimators are scored on the same label instants: windows of the longest
window length any of them needs, each estimator reading its own last N
samples. Least squares gets its window chosen on the training split of the
same dataset (lowest vector RMSE over N = 2 … 10); beside it, the window that would
have been best on the test windows themselves, labelled as an oracle (no estimator
can choose it: it shows how much the score depends on the window's timing). Metrics (m/s², body FRD):
vector RMSE √(mean ‖a − â‖²) and per-axis RMSE over the windows where the
estimator gives an estimate, per-axis correlation of estimate and label (in
the JSON); availability is that fraction.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from auvsim import jsonio
from auvsim.data.labels import DEFAULT_LABEL_SOURCE
from auvsim.data.reader import Dataset
from auvsim.data.windows import load_windows
from auvsim.estimation.interface import (
    PREDICT_TIMEOUT_S,
    EstimatorError,
    call_predict,
    check_label,
    load_estimator,
)
from auvsim.estimation.least_squares import ZeroPredictor, select_ls_window
from auvsim.estimation.metrics import metrics

LS_CANDIDATES = range(2, 11)


def evaluate(
    ds: Dataset,
    models: list,
    split: str = "test",
    label: str = "vdot_b",
    ls_train_trajectories=None,
    names: list[str] | None = None,
    label_source: str = DEFAULT_LABEL_SOURCE,
    test_trajectories=None,
    timeout_s: float = PREDICT_TIMEOUT_S,
) -> dict:
    """Score zero, least squares (window chosen on the training split, or on ls_train_trajectories)
    and each model on the `split` trajectories (or test_trajectories); label_source as in
    auvsim.data.windows.trajectory_windows."""
    ests = [load_estimator(m) for m in models]
    names = names or [getattr(e, "name", f"model{i}") for i, e in enumerate(ests)]
    n_max = max([e.window for e in ests] + [max(LS_CANDIDATES)])
    train = load_windows(ds, "train", n_max, label, trajectories=ls_train_trajectories, label_source=label_source)
    ls = select_ls_window(train.X, train.t, train.valid, train.y, LS_CANDIDATES)
    test = load_windows(ds, split, n_max, label, trajectories=test_trajectories, label_source=label_source)
    if len(test) == 0:
        raise ValueError(f"no {split} windows of length {n_max} in {ds.path}")
    rows, preds = {}, {}
    for name, est in zip(names, ests):
        check_label(est, name, label)
    for name, est in [("zero", ZeroPredictor()), (f"least squares (N={ls.window})", ls)] + list(zip(names, ests)):
        a, ok = call_predict(est, name, test.X, test.t, test.valid, timeout_s)
        bad = ok & ~np.isfinite(a).all(1)
        if bad.any():
            raise EstimatorError(
                f"estimator {name}: returned NaN or infinity for {int(bad.sum())} of {len(ok)} "
                "windows without abstaining (set available = False instead)"
            )
        rows[name] = metrics(a, ok, test.y)
        preds[name] = (a, ok)
    oracle = select_ls_window(test.X, test.t, test.valid, test.y, LS_CANDIDATES)
    rows[oracle_name(oracle.window)] = metrics(*oracle.predict(test.X, test.t, test.valid), test.y) | {"oracle": True}
    return {
        "label": label,
        "label_source": label_source,
        "split": split,
        "dataset": str(ds.path),
        "windows": len(test),
        "window_length": n_max,
        "ls_window": ls.window,
        "ls_oracle_window": oracle.window,
        "results": rows,
        "_preds": preds,
        "_test": test,
    }


def oracle_name(window: int) -> str:
    return f"LS oracle N={window} (test-chosen)"


def prediction_figure(test, preds, label: str, max_trajectories: int = 3):
    """prediction.png: truth and each model's estimate against time, one column per test trajectory
    (the first max_trajectories), one row per axis; gaps where an estimator abstains."""
    import matplotlib.pyplot as plt

    tids = list(dict.fromkeys(test.tid))[:max_trajectories]
    fig, ax = plt.subplots(3, len(tids), figsize=(6 * len(tids) + 2, 8), sharex="col", squeeze=False)
    for c, tid in enumerate(tids):
        sel = test.tid == tid
        t = test.t[sel, -1]
        for i, axis in enumerate("xyz"):
            a_ = ax[i, c]
            a_.plot(t, test.y[sel, i], "k", lw=2, label="truth")
            for name, (a, ok) in preds.items():
                if name != "zero":
                    a_.plot(t, np.where(ok[sel], a[sel, i], np.nan), lw=1, label=name)
            if c == 0:
                a_.set(ylabel=f"{label} {axis} [m/s²]")
        ax[0, c].set_title(f"trajectory {tid} ({label}, body FRD)")
        ax[-1, c].set(xlabel="t [s]")
    ax[0, -1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return fig


def error_tails(test, preds, label: str):
    """errors.png: per axis, the share of windows whose |estimate − label| exceeds e, against e (log-log),
    one line style per estimator: the tails, where estimators differ, stay readable. Also marks each
    estimator's 95th percentile."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    styles = ["-", "--", "-.", ":"]
    lows = [np.percentile(np.abs(a[ok] - test.y[ok]), 1) for a, ok in preds.values() if ok.any()]
    lo = max(1e-6, 0.5 * min(lows)) if lows else 1e-6
    for i, axis in enumerate("xyz"):
        for k, (name, (a, ok)) in enumerate(preds.items()):
            e = np.sort(np.abs(a[ok, i] - test.y[ok, i]))
            if not len(e):
                continue
            frac = 1.0 - np.arange(len(e)) / len(e)
            (line,) = ax[i].plot(np.maximum(e, 1e-6), frac, styles[k % 4], color=f"C{k % 10}", lw=1.5, label=name)
            ax[i].axvline(np.percentile(e, 95), color=line.get_color(), lw=0.6, alpha=0.6)
        ax[i].set(
            xscale="log",
            yscale="log",
            ylim=(1.0 / max(len(test.y), 1), 1.05),
            xlim=(lo, None),
            xlabel=f"|estimate − label|, {axis} [m/s²] ({label}, body FRD)",
        )
        ax[i].grid(True, which="major", alpha=0.3)
    ax[0].set(ylabel="share of windows with a larger error")
    ax[0].legend(fontsize=8, loc="lower left")
    fig.suptitle("error tails (error = estimate − label; thin vertical lines: 95th percentiles)")
    fig.tight_layout()
    return fig


def table(res: dict) -> str:
    """The results as a text table (m/s²)."""
    lines = [
        f"label {res['label']} ({'d/dt of body velocity' if res['label'] == 'vdot_b' else 'inertial acceleration in body'}),"
        f"{' labels by central differences,' if res.get('label_source') == 'central_difference' else ''}"
        f" {res['split']} split, {res['windows']} windows",
        f"{'estimator (RMSE in m/s²)':<34} {'RMSE':>8} {'x':>8} {'y':>8} {'z':>8} {'avail':>6}",
    ]
    for name, r in res["results"].items():
        x, y, z = r["rmse_xyz"]
        lines.append(f"{name:<34} {r['rmse']:8.4f} {x:8.4f} {y:8.4f} {z:8.4f} {r['availability']:6.2f}")
    return "\n".join(lines)


def save(res: dict, out: Path) -> None:
    """JSON and figures: prediction vs truth (up to three test trajectories), error tails."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(jsonio.dumps({k: v for k, v in res.items() if not k.startswith("_")}, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    test, preds = res["_test"], res["_preds"]
    fig = prediction_figure(test, preds, res["label"])
    fig.savefig(out / "prediction.png", dpi=80)
    plt.close(fig)
    fig = error_tails(test, preds, res["label"])
    fig.savefig(out / "errors.png", dpi=80)
    plt.close(fig)
