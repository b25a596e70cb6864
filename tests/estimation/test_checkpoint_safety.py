"""Checkpoints are untrusted input: weights-only loading, so a pickle payload never runs, and
malformed contents are refused by name (ValueError), through every entry point that reads one."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from auvsim.estimation.cnn_lstm import CNNLSTMConfig, CNNLSTMEstimator
from auvsim.estimation.hybrid import HybridEstimator
from auvsim.estimation.interface import load_estimator
from tests.helpers_recording import write_recording

ROOT = Path(__file__).resolve().parents[2]


class Payload:
    """Unpickling this object would create `marker` (what a hostile checkpoint would do)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def hostile_checkpoint(tmp_path) -> tuple[Path, Path]:
    marker = tmp_path / "ran.txt"
    est = CNNLSTMEstimator(CNNLSTMConfig())
    path = tmp_path / "evil.pt"
    torch.save({**est.state(), "label": "vdot_b", "extra": Payload(marker)}, path)
    return path, marker


def test_a_pickle_payload_is_refused_by_name_and_runs_nothing(tmp_path):
    path, marker = hostile_checkpoint(tmp_path)
    for load in (CNNLSTMEstimator.load, load_estimator):
        with pytest.raises(ValueError, match="refused: the checkpoint holds objects other than tensors"):
            load(str(path))
    assert not marker.exists()


@pytest.mark.parametrize(
    "command",
    [
        ["-m", "auvsim.cli", "evaluate", "--model", "{pt}", "--data", "{h5}"],
        ["-m", "auvsim.cli", "train", "finetune", "--init", "{pt}", "--data", "{h5}", "--out", "{out}"],
    ],
)
def test_the_command_line_refuses_it_with_exit_2_and_no_traceback(tmp_path, command):
    path, marker = hostile_checkpoint(tmp_path)
    write_recording(tmp_path / "rec.h5", {"rec01": 0.0})
    args = [a.format(pt=path, h5=tmp_path / "rec.h5", out=tmp_path / "o") for a in command]
    r = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and "refused" in r.stderr
    assert not marker.exists()


def test_saved_checkpoints_hold_only_plain_data(tmp_path):
    """What the project writes loads weights-only, numpy values in the extras included."""
    est = CNNLSTMEstimator(CNNLSTMConfig())
    est.save(tmp_path / "m.pt", history={"val_loss": [np.float64(0.5)], "best_epoch": np.int64(3)}, label="vdot_b")
    back = CNNLSTMEstimator.load(tmp_path / "m.pt")
    assert back.checkpoint["history"] == {"val_loss": [0.5], "best_epoch": 3}
    for k, v in est.model.state_dict().items():
        assert torch.equal(back.model.state_dict()[k], v)


def _broken(tmp_path, **change):
    est = CNNLSTMEstimator(CNNLSTMConfig())
    ck = {**est.state(), **change}
    path = tmp_path / "b.pt"
    torch.save(ck, path)
    return str(path)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"state_dict": {}}, "weights do not fit"),
        ({"config": {"window": "ten"}}, "weights do not fit"),
        ({"config": {"colour": 3}}, "'config' must be a dict"),
        ({"x_std": [1.0, 0.0, 1.0]}, "'x_std' must be 3 finite numbers > 0"),
        ({"y_mean": ["a", "b", "c"]}, "'y_mean' must be 3 finite numbers"),
        ({"x_mean": [1.0, 2.0]}, "'x_mean' must be 3 finite numbers"),
        ({"hybrid": {"ls_window": 4}}, "'hybrid' must hold"),
        ({"hybrid": {"ls_window": 4.5, "bound": [1, 1, 1], "amp_edge": 1, "gate_factor": 1.5}}, "integer >= 2"),
        ({"hybrid": {"ls_window": 4, "bound": [1, float("inf"), 1], "amp_edge": 1, "gate_factor": 1.5}}, "finite"),
        (  # a linear-filter core and a least-squares window at once: which one is meant?
            {"hybrid": {"ls_window": 4, "core": {}, "bound": [1, 1, 1], "amp_edge": 1, "gate_factor": 1.5}},
            "one of ls_window or core",
        ),
        ({"hybrid": {"core": {"gains": [[1]]}, "bound": [1, 1, 1], "amp_edge": 1, "gate_factor": 1.5}}, "not a linear"),
        (
            {
                "hybrid": {
                    "core": {"format": "auvsim linear filter 1", "gains": [[1.0]] * 3, "offset": [0, "x", 0]},
                    "bound": [1, 1, 1],
                    "amp_edge": 1,
                    "gate_factor": 1.5,
                }
            },
            "bad hybrid entry",
        ),
    ],
)
def test_malformed_contents_are_refused_by_name(tmp_path, change, message):
    with pytest.raises(ValueError, match=message):
        load_estimator(_broken(tmp_path, **change))


def test_a_hybrid_checkpoint_still_round_trips(tmp_path):
    corr = CNNLSTMEstimator(CNNLSTMConfig(), name="h")
    HybridEstimator(4, corr, np.array([0.1, 0.2, 0.3]), 0.05).save(tmp_path / "h.pt", label="vdot_b")
    back = load_estimator(str(tmp_path / "h.pt"))
    assert isinstance(back, HybridEstimator) and back.core.window == 4
    np.testing.assert_array_equal(back.bound, [0.1, 0.2, 0.3])
