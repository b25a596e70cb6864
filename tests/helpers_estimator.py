"""A user estimator for the plug-in test: predicts the last velocity difference."""

import numpy as np


class LastDifference:
    name = "last_difference"
    window = 2

    def predict(self, X, t, valid):
        ok = valid[:, -2:].all(1)
        a = np.full((len(X), 3), np.nan)
        a[ok] = (X[ok, -1] - X[ok, -2]) / (t[ok, -1] - t[ok, -2])[:, None]
        return a, ok


class Crashes:
    name = "crashes"
    window = 3

    def predict(self, X, t, valid):
        raise RuntimeError("boom")


class SilentNaN:
    """Claims an estimate for every window but returns NaN where samples are missing."""

    name = "silent_nan"
    window = 3

    def predict(self, X, t, valid):
        return X[:, -1] - X[:, -2], np.ones(len(X), bool)


class Hangs:
    """Never returns in any time a person would wait (a hung estimator)."""

    name = "hangs"
    window = 2

    def predict(self, X, t, valid):
        import time

        time.sleep(60.0)
        return np.zeros((len(X), 3)), np.ones(len(X), bool)
