"""Regime features of the leave-one-regime-out folds (experiments/regime_folds.py) against a hand-built recording."""

from __future__ import annotations

import numpy as np
import pytest

from auvsim.calibration.dvl import calibrate
from experiments.regime_folds import REGIMES, features, regimes
from tests.helpers_recording import write_recording


def test_features_and_regimes_of_a_hand_built_recording(tmp_path):
    write_recording(tmp_path / "r.h5", {"snapir01": -1.5, "snapir02": -0.5}, n=360)
    cal = calibrate(tmp_path / "r.h5", tmp_path / "cal")
    f = features(tmp_path / "r.h5", cal)
    # yaw = 0.3 sin(2π t / 90): |yaw rate| is a |sine| of amplitude 0.3 · 2π / 90 rad/s, whose 90th
    # percentile is its amplitude times sin(0.9 π / 2) (central differences at 1 Hz: 0.08 % low)
    expected = np.degrees(0.3 * 2 * np.pi / 90) * np.sin(0.45 * np.pi)
    for tid, lead in (("snapir01", 1.5), ("snapir02", 0.5)):
        assert f[tid]["yaw_rate_p90_degps"] == pytest.approx(expected, rel=0.01)
        assert f[tid]["dvl_lead_s"] == pytest.approx(lead, abs=0.05)
        # heave 0.1 sin(2π t / 25) in body axes: its derivative's std 0.1 · 2π / 25 / √2, plus the small
        # rotation of surge and sway into z by the pitch and roll
        assert f[tid]["vdot_z_std_mps2"] == pytest.approx(0.1 * 2 * np.pi / 25 / np.sqrt(2), rel=0.1)
    r = regimes(f)
    assert set(r) == set(REGIMES)
    assert r["short DVL lead"] == [2] and r["hard turning"] == [] and r["heave"] == []
