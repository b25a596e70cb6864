"""The coverage check's features of a generated set (experiments/coverage.py)."""

from __future__ import annotations

import numpy as np
import pytest

from auvsim.data.config import load_preset
from auvsim.data.generate import generate
from auvsim.data.reader import open_dataset
from experiments.coverage import synthetic_features


def test_the_synthetic_lead_is_the_drawn_latency_and_the_depth_the_truths(tmp_path):
    cfg = load_preset("quick")
    cfg["dataset"].update(trajectories=2, batch_size=2, duration_s=40.0, seed=3)
    cfg["dvl"]["latency_s"] = [-0.8, -0.8]
    generate(cfg, tmp_path / "s.h5", progress=False)
    f = synthetic_features(tmp_path / "s.h5")
    with open_dataset(tmp_path / "s.h5") as ds:
        z = {t: ds.load(t, groups=("truth",))["truth"]["pos_ned_m"][:, 2].mean() for t in ds.trajectories()}
    assert len(f) == 2
    for tid, feats in f.items():
        assert feats["dvl_lead_s"] == pytest.approx(0.8, abs=1e-9)
        assert feats["depth_mean_m"] == pytest.approx(float(z[tid]))
        assert np.isfinite(feats["vdot_z_std_mps2"]) and feats["vdot_z_std_mps2"] > 0
