"""The stress-test harness on a small grid: metrics, abstention accounting, outputs, reproducibility."""

import csv
import re

import numpy as np
import pytest

from auvsim.stress.grid import GridError, load_grid
from auvsim.stress.run import main
from auvsim.stress.scenarios import plan_simulations

BASE = {
    "name": '"test"',
    "seed": "1",
    "vehicles_per_scenario": "2",
    "duration_s": "100.0",
    "window": "6",
    "maneuvers": '["straight", "heading_change"]',
    "currents_mps": "[0.0]",
    "noise_mps": "[0.02]",
    "conditions": '["nominal", "two_beams", "random_p20", "outage_5", "outage_30", "near_max_range"]',
    "outage_start_s": "40.0",
    "after_outage_s": "10.0",
}


def small_grid(tmp_path, **over):
    p = tmp_path / "grid.toml"
    p.write_text("\n".join(f"{k} = {v}" for k, v in {**BASE, **over}.items()) + "\n")
    return p


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    d = tmp_path_factory.mktemp("stress")
    grid = small_grid(d)
    out = d / "out"
    assert (
        main(
            [
                "--grid",
                str(grid),
                "--out",
                str(out),
                "--estimator",
                "tests.helpers_estimator:Crashes",
                "--estimator",
                "tests.helpers_estimator:SilentNaN",
            ]
        )
        == 0
    )
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    return out, rows, grid


def _row(rows, scen_part, est):
    return next(r for r in rows if scen_part in r["scenario"] and r["estimator"] == est)


def test_outputs_exist(result):
    out, rows, _ = result
    for name in ("results.csv", "results.json", "report.md", "heatmap.png", "outage.png", "timeseries.png"):
        assert (out / name).exists(), name
    assert len({r["scenario"] for r in rows}) == 2 * 6
    assert "python -m auvsim.stress.run" in (out / "report.md").read_text()


def test_abstention_and_failure_accounting(result):
    _, rows, _ = result
    for r in rows:
        assert int(r["estimates"]) + int(r["abstentions"]) + int(r["silent_nan"]) == int(r["windows"])
    crash = _row(rows, "straight/nominal", "crashes")
    assert crash["crashes"] == "1" and float(crash["availability"]) == 0.0
    silent = _row(rows, "straight/outage_30", "silent_nan")
    assert int(silent["silent_nan"]) > 0  # counted, and never scored
    assert np.isfinite(float(silent["rmse"]))
    zero = _row(rows, "straight/outage_30", "zero")
    assert float(zero["availability"]) == 1.0
    # least squares abstains when fewer than two samples in its window are valid
    ls2 = _row(rows, "straight/outage_30", "ls2")
    per_vehicle = int(ls2["windows"]) / 2
    # 30 pings without lock, and the first ping after has only one valid sample in its window
    assert float(ls2["availability"]) == pytest.approx(1 - 31 / per_vehicle)
    assert np.isfinite(float(ls2["rmse_after_outage"]))
    # two beams lost for the whole run: no bottom lock, nothing but the zero predictor estimates
    assert float(_row(rows, "straight/two_beams", "ls4")["availability"]) == 0.0
    # near the maximum range the lock comes and goes with the bottom relief
    assert float(_row(rows, "heading_change/near_max_range", "ls4")["availability"]) < 1.0


def test_least_squares_beats_zero_when_turning(result):
    _, rows, _ = result
    assert float(_row(rows, "heading_change/nominal", "ls4")["rmse"]) < float(
        _row(rows, "heading_change/nominal", "zero")["rmse"]
    )


def test_reproducible_from_seed(result, tmp_path):
    out, rows, grid = result
    assert (
        main(
            [
                "--grid",
                str(grid),
                "--out",
                str(tmp_path / "again"),
                "--estimator",
                "tests.helpers_estimator:Crashes",
                "--estimator",
                "tests.helpers_estimator:SilentNaN",
            ]
        )
        == 0
    )
    with open(tmp_path / "again" / "results.csv") as fh:
        again = list(csv.DictReader(fh))
    assert again == rows


def test_default_grid_plan_and_bad_grids(tmp_path):
    grid = load_grid()
    sims = plan_simulations(grid)
    assert len(sims) == 6 * 4  # per maneuver: nominal, deep and canyon seabeds, plus the second current
    assert sum(len(s["dvls"]) for s in sims) == 6 * (11 + 2 + 1)
    with pytest.raises(GridError, match="grid.conditions: unknown"):
        load_grid(small_grid(tmp_path, conditions='["nominal", "sunny"]'))
    with pytest.raises(GridError, match="does not fit"):
        load_grid(small_grid(tmp_path, conditions='["outage_120"]'))


def test_overnight_grid_is_the_full_product():
    grid = load_grid("overnight")
    sims = plan_simulations(grid)
    # per maneuver and current: nominal, deep and canyon seabeds; every condition x noise level
    assert len(sims) == 6 * 3 * 3
    assert sum(len(s["dvls"]) for s in sims) == 6 * 3 * 11 * 3
    assert load_grid("default")["name"] == "default"


def test_summary_tables_are_computed_from_the_rows():
    from auvsim.stress.report import summary_tables

    rows = []
    for m, base in (("straight", 0.01), ("heading_change", 0.05)):
        for cond, f, av in (("nominal", 1.0, 1.0), ("outage_30", 2.0, 0.9)):
            for e, g in (("zero", 1.0), ("ls4", 0.5)):
                rows.append(
                    {
                        "maneuver": m,
                        "condition": cond,
                        "noise_mps": 0.02,
                        "current_mps": 0.0,
                        "estimator": e,
                        "rmse": base * f * g,
                        "availability": av,
                        "crash_reason": None,
                    }
                )
        rows.append(
            {
                "maneuver": m,
                "condition": "nominal",
                "noise_mps": 0.05,
                "current_mps": 0.0,
                "estimator": "ls4",
                "rmse": 9.0,
                "availability": 1.0,
                "crash_reason": None,
            }
        )
        rows.append(
            {
                "maneuver": m,
                "condition": "nominal",
                "noise_mps": 0.05,
                "current_mps": 0.0,
                "estimator": "zero",
                "rmse": 1.0,
                "availability": 1.0,
                "crash_reason": "boom",
            }
        )
    text = summary_tables(rows)
    assert "nominal DVL, noise 0.02 m/s, current 0 m/s" in text
    assert "| heading_change | 0.0500 | 0.0250 |" in text
    # outage_30 mean over the two maneuvers: zero (0.02 + 0.10)/2, ls4 half of it, availability 0.90
    assert "| outage_30 | 0.0600 (0.90) | 0.0300 (0.90) |" in text
    assert "| nominal, noise 0.05 m/s, current 0 m/s | 1.0000 | 9.0000 |" in text
    assert "Crashed: zero: boom" in text


def test_user_defined_dvl_conditions_and_missions(tmp_path):
    """Any outage length, any start, any beam set, and a grid's own mission, end to end."""
    from auvsim.sensors.dvl import Outage
    from auvsim.stress.grid import condition
    from auvsim.stress.scenarios import dvl_for

    p = tmp_path / "custom.toml"
    p.write_text(
        'name = "custom"\nseed = 2\nvehicles_per_scenario = 1\nduration_s = 80.0\nwindow = 4\n'
        'maneuvers = ["box"]\nconditions = ["nominal", "outage_17", "port_pair"]\noutage_start_s = 30.0\n'
        "[dvl_conditions.port_pair]\noutage_start_s = 10.0\noutage_s = 25.0\nbeams = [1, 2]\n"
        "[missions.box]\nstart = {speed_mps = 1.8, depth_m = 12.0}\n"
        'segments = [{type = "straight", duration_s = 40.0}, {type = "heading_change", delta_deg = 90.0, '
        "duration_s = 40.0}]\n"
    )
    grid = load_grid(p)
    assert dvl_for(condition(grid, "port_pair"), 0.02, grid).outages == (Outage(10.0, 35.0, (1, 2)),)
    assert dvl_for(condition(grid, "outage_17"), 0.02, grid).outages == (Outage(30.0, 47.0, "all"),)
    out = tmp_path / "out"
    assert main(["--grid", str(p), "--out", str(out)]) == 0
    with open(out / "results.csv") as fh:
        rows = {(r["condition"], r["estimator"]): r for r in csv.DictReader(fh)}
    # two of four beams lost for 25 of 80 pings: no bottom lock there, least squares abstains
    assert float(rows[("port_pair", "ls2")]["availability"]) < float(rows[("nominal", "ls2")]["availability"])
    assert np.isfinite(float(rows[("outage_17", "zero")]["rmse_in_outage"]))
    assert not np.isfinite(float(rows[("port_pair", "zero")]["rmse_in_outage"]))  # not an all-beam outage
    for bad, needle in (
        ("[dvl_conditions.x]\noutage_s = 90.0\n", "does not fit"),
        ("[dvl_conditions.x]\noutage_s = 5.0\nbeams = [0, 5]\n", "beam numbers 1-4"),
        ("[dvl_conditions.x]\nloss = 0.1\n", "unknown key(s) ['loss']"),
        ('[missions.x]\nsegments = [{type = "loop", duration_s = 5.0}]\n', "grid.missions.x"),
    ):
        q = tmp_path / "bad.toml"
        q.write_text('duration_s = 80.0\nmaneuvers = ["straight"]\nconditions = ["nominal"]\n' + bad)
        with pytest.raises(GridError, match=re.escape(needle)):
            load_grid(q)
