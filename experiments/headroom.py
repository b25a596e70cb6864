"""How much of the sea label is there to gain beyond a sea-only filter? `python -m experiments.headroom`.

    python -m experiments.headroom --write docs/headroom.md [--sea ../shared/data/snapir_akit]

Issue 30 asks synthetic pre-training to beat sea-only training by 10 % on left-out regimes, and
the best models there are linear filters fitted on the other regimes' sea data
(docs/regime_folds.md). This measures, per fold of experiments/regime_folds.py (and the paper's
split, 1-7 -> 8-10) and per protocol, how far any estimator of a given family could get below
that sea-only filter if it had seen the test regime itself. Three families of ridge regressions
on the last DVL samples (FAMILIES; vdot_b RMSE, m/s², over the same test windows):

- fitted on the other regimes: trained on the fold's training trajectories, its lags and ridge
  chosen on their validation windows (the last 20 % of each), as the sea-only filter is;
- same regime, cross-fitted: the test trajectories cut into BLOCKS contiguous stretches each;
  every stretch predicted by the family fitted on the other stretches of the test trajectories
  (no window sharing a ping with the stretch), with the lags and ridge chosen above: what a
  prior that knew the test regime perfectly could reach at best, out of sample;
- fitted on the test windows: in sample, no ridge (optimistic: it also fits the test noise).

Nothing here selects or tunes a model: the test trajectories are fitted only to bound what
is possible, never to choose. Sea data is imported into a temporary folder and removed after.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from auvsim import console
from auvsim.calibration.dvl import calibrate
from auvsim.data.reader import open_dataset
from auvsim.data.windows import Windows, load_windows
from auvsim.estimation.least_squares import select_ls_window
from auvsim.estimation.linear_filter import LAGS, RIDGES, differences, ridge_solve
from auvsim.importers.align import align_dataset
from auvsim.importers.snapir import import_snapir
from auvsim.training.data import train_val

from .regime_folds import DEFAULT_SEA, features, regimes

#: DVL samples per window (the largest of LAGS plus one)
WINDOW = max(LAGS) + 1
#: contiguous stretches per test trajectory for the same-regime cross-fit
BLOCKS = 5
FAMILIES = {
    "linear filter": "each axis on its own finite-difference accelerations (auvsim.estimation.linear_filter)",
    "cross-axis filter": "each axis on all three axes' finite-difference accelerations",
    "cross-axis + velocity": "the cross-axis filter plus the newest velocity (3), its pairwise products and "
    "squares (6) and its products with the newest differences (9): a quadratic model of the window",
}
REFERENCES = ("fitted on the other regimes", "same regime, cross-fitted", "fitted on the test windows")
PAPER_SPLIT = "paper split (8-10)"


def design(w: Windows, lags: int, family: str) -> tuple[list[np.ndarray], np.ndarray, int]:
    """([A_x, A_y, A_z] design matrices [M, p] of one family, their first column the offset's ones and
    the next n_diff the finite differences (body FRD, m/s²; the velocities of the quadratic family in
    m/s); ok [M]: the window's last lags + 1 samples valid; n_diff)."""
    d, ok = differences(w.X, w.t, w.valid, lags)  # [M, lags, 3], newest first
    m = len(d)
    ones = np.ones((m, 1))
    if family == "linear filter":
        return [np.c_[ones, d[:, :, k]] for k in range(3)], ok, lags
    cols = [ones, d.reshape(m, -1)]
    if family == "cross-axis + velocity":
        v = np.where(ok[:, None], w.X[:, -1, :], 0.0)
        i, j = np.triu_indices(3)
        cols += [v, v[:, i] * v[:, j], (v[:, :, None] * d[:, 0, None, :]).reshape(m, 9)]
    elif family != "cross-axis filter":
        raise ValueError(f"unknown family {family!r} (one of {', '.join(FAMILIES)})")
    A = np.concatenate(cols, axis=1)
    return [A, A, A], ok, 3 * lags


def fit(As: list[np.ndarray], y: np.ndarray, ridge: float, n_diff: int) -> list[np.ndarray]:
    """Per-axis ridge weights (linear_filter.ridge_solve), the offset free: the differences'
    weights penalised by ridge·mean(d²)·M, their mean square taken over all of them (as
    linear_filter's ridge without a prior), every other column by ridge·mean(column²)·M."""
    out = []
    for k, A in enumerate(As):
        sq = np.mean(A[:, 1:] ** 2, axis=0)
        sq[:n_diff] = np.mean(A[:, 1 : 1 + n_diff] ** 2)
        out.append(ridge_solve(A, y[:, k], np.r_[0.0, ridge * np.maximum(sq, 1e-12) * len(A)]))
    return out


def predict(As: list[np.ndarray], weights: list[np.ndarray]) -> np.ndarray:
    return np.stack([A @ wk for A, wk in zip(As, weights)], axis=1)


def _rmse(a: np.ndarray, y: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - y) ** 2, axis=1))))


def _rows(w: Windows, lags: int, family: str):
    """(design matrices, labels, n_diff) of the windows a family can use (labels finite)."""
    As, ok, n_diff = design(w, lags, family)
    ok = ok & np.isfinite(w.y).all(1)
    return [A[ok] for A in As], w.y[ok], n_diff


def choose(train: Windows, val: Windows, family: str) -> tuple[int, float, list[np.ndarray]]:
    """(lags, ridge, weights) of the lowest validation RMSE over LAGS x RIDGES."""
    best = None
    for lags in (n for n in LAGS if n + 1 <= train.X.shape[1]):
        At, yt, n_diff = _rows(train, lags, family)
        Av, yv, _ = _rows(val, lags, family)
        for ridge in RIDGES:
            w = fit(At, yt, ridge, n_diff)
            r = _rmse(predict(Av, w), yv)
            if best is None or r < best[0]:
                best = (r, lags, ridge, w)
    if best is None:
        raise ValueError("headroom: too few training windows for any lag")
    return best[1:]


def stretches(w: Windows, blocks: int = BLOCKS) -> np.ndarray:
    """Each window's stretch [M] (0..blocks-1): contiguous in its last ping, per trajectory."""
    out = np.zeros(len(w), int)
    for tid in np.unique(w.tid):
        m = w.tid == tid
        edges = np.quantile(w.ping[m], np.linspace(0, 1, blocks + 1)[1:-1])
        out[m] = np.searchsorted(edges, w.ping[m], side="right")
    return out


def cross_fit_mask(w: Windows, block: np.ndarray, b: int) -> np.ndarray:
    """Windows that may be fitted to predict stretch b: other stretches, and no ping shared with
    any window of stretch b of the same trajectory (a window spans WINDOW pings)."""
    keep = block != b
    n = w.X.shape[1]
    for tid in np.unique(w.tid[block == b]):
        held = w.ping[(w.tid == tid) & (block == b)]
        lo, hi = held.min() - (n - 1), held.max() + (n - 1)
        keep &= ~((w.tid == tid) & (w.ping >= lo) & (w.ping <= hi))
    return keep


def score_fold(train: Windows, val: Windows, test: Windows) -> dict:
    """{family: {reference: RMSE, "lags", "ridge"}}, {"zero": RMSE, "least squares": RMSE,
    "ls_window": N} (least squares with its window chosen on the training windows) on the test
    windows every family can use (the largest lag's)."""
    out = {}
    _, ok_all = differences(test.X, test.t, test.valid, max(LAGS))
    ok_all &= np.isfinite(test.y).all(1)
    test = test.subset(ok_all)
    block = stretches(test)
    for family in FAMILIES:
        lags, ridge, w = choose(train, val, family)
        As, _, n_diff = design(test, lags, family)
        row = {"lags": lags, "ridge": ridge, REFERENCES[0]: _rmse(predict(As, w), test.y)}
        cross = np.full(test.y.shape, np.nan)
        for b in range(BLOCKS):
            fitm = cross_fit_mask(test, block, b)
            wb = fit([A[fitm] for A in As], test.y[fitm], ridge, n_diff)
            cross[block == b] = predict([A[block == b] for A in As], wb)
        row[REFERENCES[1]] = _rmse(cross, test.y)
        row[REFERENCES[2]] = _rmse(predict(As, fit(As, test.y, 0.0, n_diff)), test.y)
        out[family] = row
    out["zero"] = _rmse(np.zeros_like(test.y), test.y)
    ls = select_ls_window(train.X, train.t, train.valid, train.y)
    out["least squares"], out["ls_window"] = _rmse(ls.predict(test.X, test.t, test.valid)[0], test.y), ls.window
    out["windows"] = len(test)
    return out


def run(args) -> dict:
    """{(fold, protocol): score_fold(...)} and the folds {name: (train, test)}."""
    results = {}
    with tempfile.TemporaryDirectory(prefix="auvsim-sea-") as tmp:
        tmp = Path(tmp)
        files = {"as recorded": tmp / "snapir.h5", "aligned": tmp / "snapir_aligned.h5"}
        import_snapir(args.sea, files["as recorded"], train="1-10", test="")
        cal = calibrate(files["as recorded"], tmp / "cal", command="headroom: every trajectory on its own")
        align_dataset(files["as recorded"], files["aligned"], cal)
        folds = {
            name: ([k for k in range(1, 11) if k not in test], test)
            for name, test in regimes(features(files["as recorded"], cal)).items()
        }
        folds[PAPER_SPLIT] = (list(range(1, 8)), [8, 9, 10])
        for protocol, path in files.items():
            with open_dataset(path) as ds:
                for name, (train, test) in folds.items():
                    names = [f"snapir{k:02d}" for k in train]
                    tr, va = train_val(ds, WINDOW, "vdot_b", trajectories=names)
                    te = load_windows(ds, None, WINDOW, "vdot_b", trajectories=[f"snapir{k:02d}" for k in test])
                    results[(name, protocol)] = score_fold(tr, va, te)
                    console.logger("headroom").info(f"{name}, {protocol}: done")
    return {"results": results, "folds": folds}


def summary(res: dict) -> list[str]:
    """The summary table and, per protocol, the range of gains a same-regime fit could give."""
    same = REFERENCES[1]
    lines = [
        "Gain: 1 minus a same-regime cross-fit's RMSE over the sea-only linear filter's (the sea-only model the "
        "fine-tuned models tie with in docs/regime_folds.md). *Best family*: the lowest of the three on the test "
        "windows, an optimistic choice. Least squares: its window N chosen on the fold's training windows.",
        "",
        "| fold | protocol | sea-only linear filter | linear filter, same regime (gain) "
        "| best family, same regime (gain) | best family, in sample | least squares (N) | zero |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    gains = {}
    for (name, protocol), r in res.items():
        sea = r["linear filter"][REFERENCES[0]]
        best = min(FAMILIES, key=lambda f: r[f][same])
        lin, top = 1 - r["linear filter"][same] / sea, 1 - r[best][same] / sea
        gains.setdefault(protocol, []).append((lin, top))
        lines.append(
            f"| {name} | {protocol} | {sea:.4f} | {r['linear filter'][same]:.4f} ({lin:+.0%}) "
            f"| {best} {r[best][same]:.4f} ({top:+.0%}) | {min(r[f][REFERENCES[2]] for f in FAMILIES):.4f} "
            f"| {r['least squares']:.4f} ({r['ls_window']}) | {r['zero']:.4f} |"
        )
    lines.append("")
    for protocol, g in gains.items():
        lin, top = np.array(g).T
        lines.append(
            f"- {protocol}: a linear filter fitted on the test regime itself gains {lin.min():.0%} to "
            f"{lin.max():.0%} over the sea-only one; the best of the three families {top.min():.0%} to {top.max():.0%}."
        )
    return lines


def report(done: dict, wall: float, command: str) -> str:
    res, folds = done["results"], done["folds"]
    lines = [
        "# Headroom: how far any estimator could get below the sea-only filter (vdot_b RMSE, m/s²)",
        "",
        f"Made by `{command}` in {wall:.0f} s (experiments/headroom.py). Folds of docs/regime_folds.md "
        "(each regime's trajectories tested, every other trajectory of 1-10 trained on) and the paper's split "
        "(1-7 -> 8-10); *aligned*: each trajectory's DVL moved by its own calibrated latency. Every number of a row "
        "is on the same test windows (those with 9 valid samples).",
        "",
        "Families (ridge regressions on the window's last samples):",
        "",
    ]
    lines += [f"- **{k}**: {v}" for k, v in FAMILIES.items()]
    lines += [
        "",
        "References: *fitted on the other regimes* is what sea-only training does (lags and ridge chosen on the "
        f"training trajectories' validation windows); *same regime, cross-fitted* predicts each of {BLOCKS} "
        "stretches of every test trajectory from the family fitted on the test trajectories' other stretches (the "
        "lags and ridge chosen before): the best a prior that knew the test regime could give, out of sample; "
        "*fitted on the test windows* is in sample (it fits the test noise too). As recorded, a same-regime fit "
        "also learns the test trajectories' own DVL lead, so its gain there is partly timing. The test windows are "
        "fitted only to bound what is possible; no model is chosen on them for use.",
        "",
        "## Summary",
        "",
        *summary(res),
    ]
    for name, (train, test) in folds.items():
        lines += [
            "",
            f"## {name} (test {', '.join(map(str, test))}; trained on {', '.join(map(str, train))})",
            "",
            "| family | protocol | " + " | ".join(REFERENCES) + " | lags, ridge | least squares (N) | zero | windows |",
            "| --- | --- |" + " --- |" * (len(REFERENCES) + 3),
        ]
        for protocol in ("as recorded", "aligned"):
            r = res[(name, protocol)]
            for family in FAMILIES:
                f = r[family]
                lines.append(
                    f"| {family} | {protocol} | "
                    + " | ".join(f"{f[k]:.4f}" for k in REFERENCES)
                    + f" | {f['lags']}, {f['ridge']:g} | {r['least squares']:.4f} ({r['ls_window']}) | {r['zero']:.4f} "
                    f"| {r['windows']} |"
                )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = console.parser(prog="python -m experiments.headroom", description=__doc__.splitlines()[0])
    ap.add_argument("--sea", default=str(DEFAULT_SEA), help="Snapir A-KIT folder")
    ap.add_argument("--write", help="markdown file to write (e.g. docs/headroom.md)")
    args = ap.parse_args(argv)
    command = "python -m experiments.headroom" + (f" --write {args.write}" if args.write else "")
    try:
        t0 = time.perf_counter()
        done = run(args)
        text = report(done, time.perf_counter() - t0, command)
    except (ValueError, FileNotFoundError, OSError) as exc:
        return console.error("headroom", exc)
    if args.write:
        Path(args.write).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
