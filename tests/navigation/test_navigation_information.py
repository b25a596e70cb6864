"""experiments/navigation_information.py's report: INS/DVL's position RMSE per cell and each
estimator's paired change against it, from hand-made grid records."""

import json

import pytest

from experiments.navigation_information import report


def _row(scenario, est, rmse, mode="accel_update", outage=0.0, conv=None):
    return {"scenario": scenario, "imu_grade": "tactical", "estimator": est, "nav_mode": mode,
            "outage_s": outage, "pos_rmse_m": rmse, "convergence_s": conv}  # fmt: skip


def test_the_report_pairs_each_run_with_its_own_ins_dvl_run(tmp_path):
    # two seeds, one zigzag each: INS/DVL 1.0 and 2.0 m; ls4 1.1 and 1.8 (+10 %, -10 %): mean 0, SE 10;
    # truth 0.5 and 1.0 (-50 % both); the outage row (99 m) is not read, or ls4's mean would move
    # convergence: INS/DVL 20 and 30 s, ls4 10 and 20 s, truth 5 s twice (means 25, 15, 5)
    for s, base, ls, tr in ((0, 1.0, 1.1, 0.5), (1, 2.0, 1.8, 1.0)):
        rows = [
            _row("zigzag/0", "none", base, "dvl_aided", conv=20.0 + 10 * s),
            _row("zigzag/0", "ls4", ls, conv=10.0 + 10 * s),
            _row("zigzag/0", "truth", tr, conv=5.0),
            _row("zigzag/0", "ls4", 99.0, outage=5.0),
        ]
        d = tmp_path / f"s{s}" / "noise_0.02"
        d.mkdir(parents=True)
        (d / "results.json").write_text(json.dumps({"rows": rows}))
    text = report(tmp_path)
    assert "## DVL noise 0.02 m/s (the presets'), the filter tuned to it (2 seeds)" in text
    line = next(x for x in text.splitlines() if x.startswith("| zigzag | tactical |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[2:4] == ["2", "1.500"]  # runs, mean INS/DVL RMSE
    truth, zero, ls4 = cells[4:7]
    assert truth == "-50.0 ± 0.0 %" and zero == "" and ls4 == "+0.0 ± 10.0 %"
    assert "| noise_0.02 | truth | 1: zigzag tactical -50.0 % | 0: - |" in text  # beyond 2 SE
    assert "| noise_0.02 | ls4 | 0: - | 0: - |" in text  # +10 and -10 %: within noise
    assert "noise_0.04" not in text and "0.04 m/s" not in text  # conditions not run are left out
    assert "| condition | IMU grade | INS/DVL | truth | zero | ls4 |" in text
    assert "| noise_0.02 | tactical | 25.0 | 5.0 | - | 15.0 |" in text


def test_the_predicted_change_is_the_information_through_the_turn_rate():
    """predicted_change: nothing on a straight run; an update as informative per ping as the DVL
    (|ω| σ_v = σ_a) lowers the error by 1 - 1/√2; more informative, more."""
    import numpy as np

    from experiments.navigation_information import predicted_change

    assert predicted_change(0.0, 0.02, 0.003) == 0.0
    assert predicted_change(0.15, 0.02, 0.003) == pytest.approx(100 * (1 / np.sqrt(2) - 1))
    assert predicted_change(0.15, 0.04, 0.003) == pytest.approx(100 * (1 / np.sqrt(5) - 1))
    assert predicted_change(0.15, 0.02, 0.03) > -1.0  # a DVL-based σ of 0.03 m/s²: under 1 %


def test_the_report_sets_each_estimators_prediction_beside_its_measurement(tmp_path):
    # one zigzag, two seeds, noise 0.02: truth σ 0.003 on an IMU of 0.004 m/s² and no gyro noise, so
    # σ_a = 0.005; |ω| 0.25 rad/s: |ω| σ_v = 0.005, predicted 1/√2 - 1 = -29.3 %; measured -50 % twice
    for s in (0, 1):
        rows = [
            _row("zigzag/0", "none", 1.0, "dvl_aided", conv=2.0),
            dict(_row("zigzag/0", "truth", 0.5, conv=1.0), estimator_sigma_mps2=0.003),
        ]
        d = tmp_path / f"s{s}" / "noise_0.02"
        d.mkdir(parents=True)
        (d / "results.json").write_text(json.dumps({"rows": rows}))
    inputs = {"turn_rate_rms_radps": {"zigzag": 0.25}, "speed_rms_mps": {"zigzag": 2.0},
              "imu_sample_sigma": {"tactical": {"accel_noise_mps2": 0.004, "gyro_noise_radps": 0.0}}}  # fmt: skip
    text = report(tmp_path)
    assert "What the measurement can carry" not in text  # no inputs: no prediction
    (tmp_path / "information_inputs.json").write_text(json.dumps(inputs))
    text = report(tmp_path)
    assert "| noise_0.02 | zigzag | tactical | 0.250 | -29.3 % / -50.0 ± 0.0 % |" in text
