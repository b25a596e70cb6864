"""Acceleration estimators: one interface for the zero predictor, least squares, the CNN-LSTM
and users' own estimators.

An estimator maps a batch of DVL windows to body-frame accelerations:

    predict(X, t, valid) -> (a [M, 3] m/s² in body FRD, available [M] bool)

with X [M, N, 3] the last N DVL velocities (body FRD, m/s, oldest first),
t [M, N] their stamps (s) and valid [M, N] their validity. A window the
estimator cannot handle gets available = False and NaN in `a` (an explicit
abstention, never a silent NaN). `window` is the number of samples it reads
(the last `window` of a longer window). Nothing here fits an estimator: train it
beforehand (train/ for the CNN-LSTM) and hand over the trained object.

Context (optional): an estimator whose predict takes a `context` keyword receives, where the
caller has them (the navigation filter does), the IMU samples over the window
(context["imu"]: time_s [K], specific_force_mps2 [K, 3], angular_rate_radps [K, 3], body FRD),
the filter's attitude (context["C_nb"] [3, 3], body FRD -> NED), the latest depth
(context["depth_m"], NED z, m) and the filter's estimates of the IMU's biases, which the samples
still hold (context["gyro_bias_radps"], context["accel_bias_mps2"] [3], body FRD; subtract them
from the samples), for one window (M = 1). Estimators without it are called as
above (`accepts_context`). One that answers only with a context (the zero predictor's 0 without
it) says so by `needs_context = True`; the navigation grid then calibrates no lag for it.

`load_estimator(spec)` builds one from a string: "zero", "ls" or "ls:N", "current" or
"current:N" (estimation/current_model.py: the current and sideslip model over N pings),
a CNN-LSTM or hybrid checkpoint path (*.pt), a linear filter (*.json, estimation/linear_filter.py), "package.module:callable" or "path/to/file.py:callable"
returning an estimator. A module is imported as Python would, then, if that fails, from
MODULE.py (or PACKAGE/MODULE.py) under the current directory, so that `auvsim stress
--estimator myest:make` finds ./myest.py from the console script too. Both run the user's
code by design: name only files you wrote or trust.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from auvsim.estimation.least_squares import LeastSquares, ZeroPredictor


def _import_module(mod: str):
    """A module by name (as Python imports it, else MODULE.py under the current directory) or by
    the path of its .py file."""
    import importlib.util
    import sys

    if mod.endswith(".py"):
        path = Path(mod)
    else:
        try:
            return importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            path = Path.cwd() / (mod.replace(".", "/") + ".py")
            if exc.name != mod.split(".")[0] or not path.is_file():
                raise
    if not path.is_file():
        raise ImportError(f"no file {path}")
    name = f"auvsim_user_estimator_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # pickling by reference (stress workers) finds it
    spec.loader.exec_module(module)
    return module


def accepts_context(est) -> bool:
    """True when est.predict takes a `context` keyword (see the module doc)."""
    import inspect

    try:
        params = inspect.signature(est.predict).parameters
    except (TypeError, ValueError, AttributeError):
        return False
    return "context" in params or any(p.kind == p.VAR_KEYWORD for p in params.values())


def load_estimator(spec):
    """An estimator from a spec string (see module doc) or an object with predict()."""
    if hasattr(spec, "predict"):
        return spec
    s = str(spec)
    if s == "zero":
        return ZeroPredictor()
    if s == "ls" or s.startswith("ls:"):
        return LeastSquares(_pings(s, 4))
    if s == "current" or s.startswith("current:"):
        from auvsim.estimation.current_model import CurrentSideslip

        return CurrentSideslip(_pings(s, 60))
    if s.endswith(".pt"):
        from auvsim.estimation.cnn_lstm import CNNLSTMEstimator

        if not Path(s).exists():
            raise FileNotFoundError(f"checkpoint {s} does not exist")
        est = CNNLSTMEstimator.load(s)
        if "hybrid" in est.checkpoint:  # a hybrid checkpoint: least squares + this correction
            from auvsim.estimation.hybrid import HybridEstimator

            return HybridEstimator.from_checkpoint(est)
        return est
    if s.endswith(".json"):
        from auvsim.estimation.linear_filter import LinearFilter

        return LinearFilter.load(s)
    if ":" in s:
        mod, _, attr = s.rpartition(":")
        try:
            obj = getattr(_import_module(mod), attr)
        except (ImportError, AttributeError, OSError, SyntaxError) as exc:
            raise ValueError(f"cannot import estimator {s!r}: {exc}") from None
        # a class or a factory is called; an instance is used as it is
        est = obj() if isinstance(obj, type) or (callable(obj) and not hasattr(obj, "predict")) else obj
        if not hasattr(est, "predict"):
            raise ValueError(f"{s!r} did not give an object with predict(X, t, valid)")
        if not hasattr(est, "window"):
            est.window = 1
        if not hasattr(est, "name"):
            est.name = attr
        return est
    raise ValueError(f"unknown estimator spec {s!r} (zero, ls[:N], current[:N], PATH.pt or module:callable)")


def _pings(spec: str, default: int) -> int:
    """The N of a "name:N" spec (a window in pings), default without one."""
    if ":" not in spec:
        return default
    n = spec.split(":", 1)[1]
    if not n.isdigit():
        raise ValueError(f"estimator spec {spec!r}: N must be a whole number of pings, got {n!r}")
    return int(n)


class EstimatorError(ValueError):
    """An estimator failed, returned the wrong shapes, did not return in time, or was trained
    on another label; the message names the estimator."""


#: seconds a predict() call may take per 10,000 windows (and at least this long) before it is reported
#: as hung; `auvsim evaluate` and `auvsim stress` take it as --estimator-timeout (None: no limit)
PREDICT_TIMEOUT_S = 120.0


def add_timeout_option(parser) -> None:
    """The --estimator-timeout option (s per 10,000 windows) of the commands that call estimators."""
    parser.add_argument(
        "--estimator-timeout",
        type=float,
        default=PREDICT_TIMEOUT_S,
        metavar="S",
        help="seconds an estimator's predict() may take per 10,000 windows (at least S) before it counts as hung",
    )


def check_timeout(timeout_s: float) -> float:
    """The --estimator-timeout value, refused by name unless > 0 s."""
    if not timeout_s > 0:
        raise ValueError(f"--estimator-timeout must be > 0 s, got {timeout_s:g}")
    return timeout_s


def predict_limit_s(windows: int, timeout_s: float) -> float:
    """The time one predict() call of `windows` windows may take: timeout_s per 10,000, at least timeout_s."""
    return timeout_s * max(1.0, windows / 10_000)


def call_predict(est, name: str, X, t, valid, timeout_s: float | None = PREDICT_TIMEOUT_S):
    """est.predict(X, t, valid) checked: (a [M, 3] float, available [M] bool). Raises
    EstimatorError naming the estimator when it raises, hangs past predict_limit_s(M, timeout_s)
    (run in a daemon thread, abandoned on timeout), or returns anything but an [M, 3] array and an
    [M] mask."""
    box = {}

    def target():
        try:
            box["out"] = est.predict(X, t, valid)
        except BaseException as exc:  # noqa: BLE001 — reported below with the estimator's name
            box["exc"] = exc

    if timeout_s is None:
        target()
    else:
        import threading

        th = threading.Thread(target=target, daemon=True)
        th.start()
        limit = predict_limit_s(len(X), timeout_s)
        th.join(limit)
        if th.is_alive():
            raise EstimatorError(
                f"estimator {name}: predict() did not return within {limit:g} s for {len(X)} windows "
                f"(--estimator-timeout {timeout_s:g} s per 10,000 windows)"
            )
    if "exc" in box:
        e = box["exc"]
        raise EstimatorError(f"estimator {name}: predict() raised {type(e).__name__}: {e}") from None
    out = box.get("out")
    if not isinstance(out, (tuple, list)) or len(out) != 2:
        raise EstimatorError(f"estimator {name}: predict() must return (a, available), got {type(out).__name__}")
    try:
        a = np.asarray(out[0], float)
        ok = np.asarray(out[1])
    except (TypeError, ValueError) as exc:
        raise EstimatorError(f"estimator {name}: predict() returned non-numeric output ({exc})") from None
    m = len(X)
    if a.shape != (m, 3):
        raise EstimatorError(f"estimator {name}: predict() returned a of shape {a.shape}, expected ({m}, 3)")
    if ok.shape != (m,) or ok.dtype.kind not in "bui":
        raise EstimatorError(
            f"estimator {name}: predict() returned availability of shape {ok.shape} "
            f"and dtype {ok.dtype}, expected a boolean array of shape ({m},)"
        )
    return a, ok.astype(bool)


def check_label(est, name: str, label: str) -> None:
    """Refuse a checkpoint trained on another acceleration label than the one scored."""
    trained = (getattr(est, "checkpoint", None) or {}).get("label")
    if trained is not None and trained != label:
        raise EstimatorError(
            f"estimator {name}: trained on label {trained!r}, scored against {label!r} "
            f"(pass --label {trained}, or a model trained on {label})"
        )
