"""The main job end to end on a small synthetic set and a hand-built sea folder in the Snapir layout
(10 recordings whose DVL leads by known latencies): both protocols' checkpoints, tables and latencies."""

from __future__ import annotations

import json

import pytest

from auvsim.estimation.interface import load_estimator
from auvsim.training.pipeline import main
from tests.helpers_recording import write_snapir_like_folder

LEADS = [-1.5, -1.4, -1.5, -1.45, -0.5, -0.6, -1.5, -1.4, -1.5, -1.45]


def test_main_job_trains_and_scores_both_protocols(tmp_path, capsys):
    write_snapir_like_folder(tmp_path / "sea", LEADS, n=120)
    out = tmp_path / "job"
    argv = ["--out", str(out), "--sea", str(tmp_path / "sea"), "--trajectories", "6", "--duration", "60"]
    assert main([*argv, "--epochs", "1", "--workers", "1", "-q"]) == 0
    text = capsys.readouterr().out
    for title in ("Snapir test (trajectories 8-10), as recorded", "Snapir test (trajectories 8-10), aligned"):
        assert f"--- {title}" in text
    for sub in ("", "aligned/"):
        for name in ("pretrained", "hybrid_pretrained", "sea_only", "finetuned", "hybrid"):
            assert load_estimator(str(out / sub / name / "model.pt")).window == 10
    report = json.loads((out / "report.json").read_text())
    assert set(report["protocols"]) == {"as recorded", "aligned"}
    lat = report["sea_latency_s"]
    assert [lat[f"snapir{k:02d}"] for k in range(1, 11)] == pytest.approx(LEADS, abs=0.1)
    for pr in report["protocols"].values():
        assert any(r.get("oracle") for r in pr["sea_test"].values())
    md = (out / "report.md").read_text()
    assert "one number per 400 s trajectory" in md and "LS oracle" in md
    assert not list(out.glob("**/snapir*.h5"))  # the sea import stays in a temporary folder


def test_the_default_sea_data_is_the_shared_folder_beside_the_checkout():
    """`make demo` reads Snapir from ../shared beside the repository, wherever the pipeline module
    sits inside it (it moved from train/ to auvsim/training/ once, and looked in the wrong place)."""
    from pathlib import Path

    from auvsim.training import pipeline
    from experiments import regime_folds, reproducibility

    root = Path(__file__).resolve().parents[2]
    expected = root.parent / "shared" / "data" / "snapir_akit"
    assert pipeline.DEFAULT_SEA == regime_folds.DEFAULT_SEA == reproducibility.DEFAULT_SEA == expected
