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


def test_a_fold_is_reused_only_with_its_own_trajectories_seed_and_files(tmp_path):
    """--rerun-recipe keeps a fold's synthetic sets only when they were made for the same training
    trajectories and seed."""
    import json

    from experiments.regime_folds import _reusable

    fold = tmp_path / "heave"
    fold.mkdir()
    assert _reusable(fold, [1, 2], 0) is None  # no earlier result
    (fold / "result.json").write_text(json.dumps({"train": [1, 2], "seed": 0, "wall_s": 10.0, "synthetic": {}}))
    assert _reusable(fold, [1, 2], 0) is None  # no synthetic sets
    (fold / "synthetic.h5").write_bytes(b"")
    (fold / "synthetic_aligned.h5").write_bytes(b"")
    assert _reusable(fold, [1, 2], 0)["wall_s"] == 10.0
    assert _reusable(fold, [1, 3], 0) is None and _reusable(fold, [1, 2], 1) is None
