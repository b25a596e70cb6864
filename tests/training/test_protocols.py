"""Both scoring protocols of `auvsim evaluate`: as recorded and aligned (--calibration), each with the
least-squares window chosen on training data and the oracle window chosen on the test data."""

from __future__ import annotations

import json

from auvsim.calibration.dvl import calibrate
from auvsim.training.cli import main
from tests.helpers_recording import write_recording

LEADS = {"rec01": -2.0, "rec02": -2.0, "rec03": -2.0, "rec04": -2.0}
SPLITS = {"rec01": "train", "rec02": "train", "rec03": "test", "rec04": "test"}


def test_evaluate_reports_both_protocols_and_the_oracle_window(tmp_path, capsys):
    write_recording(tmp_path / "rec.h5", LEADS, SPLITS, n=240)
    calibrate(tmp_path / "rec.h5", tmp_path / "cal")
    cal = tmp_path / "cal" / "calibration.json"
    argv = ["evaluate", "--model", "ls:2", "--data", str(tmp_path / "rec.h5"), "--out", str(tmp_path / "ev")]
    assert main([*argv, "--calibration", str(cal)]) == 0
    text = capsys.readouterr().out
    assert "--- as recorded" in text and "--- aligned (each trajectory by its own calibrated latency)" in text
    rec = json.loads((tmp_path / "ev" / "results.json").read_text())
    ali = json.loads((tmp_path / "ev" / "aligned" / "results.json").read_text())
    for res in (rec, ali):
        oracle = next(k for k, r in res["results"].items() if r.get("oracle"))
        ls = next(k for k in res["results"] if k.startswith("least squares"))
        assert oracle == f"LS oracle N={res['ls_oracle_window']} (test-chosen)"
        assert res["results"][oracle]["rmse"] <= res["results"][ls]["rmse"] + 1e-12
    # a 2 s lead: a slope centred 2 s ahead of its last sample fits the label best as recorded (N = 5:
    # centred at t − 2 + 2), while aligned a short window, less lag, wins (3 here: noise against lag)
    assert rec["ls_window"] == rec["ls_oracle_window"] == 5
    assert ali["ls_window"] < 5
    # ls:2 aligned is the backward difference of the true velocity: half an interval behind the label
    ls2 = lambda res: res["results"]["ls2"]["rmse"]  # noqa: E731
    assert ls2(ali) < ls2(rec)


def test_evaluate_refuses_a_calibration_of_other_data(tmp_path, capsys):
    write_recording(tmp_path / "a.h5", {"rec01": -1.0}, n=200)
    write_recording(tmp_path / "b.h5", {"rec01": -0.5, "rec02": 0.0}, {"rec01": "train", "rec02": "test"}, n=200)
    calibrate(tmp_path / "a.h5", tmp_path / "cal")
    cal = str(tmp_path / "cal" / "calibration.json")
    assert main(["evaluate", "--model", "zero", "--data", str(tmp_path / "b.h5"), "--calibration", cal]) == 2
    err = capsys.readouterr().err
    assert "calibrated on other DVL data" in err and "Traceback" not in err
