"""The kinematics the Snapir model is fitted to (auvsim/calibration/kinematics.py), against a recording
built by hand: a vehicle at 2 m/s whose yaw rate is a known sine and whose sway velocity is
exactly −1.5 m × yaw rate + 0.01 m/s."""

from __future__ import annotations

import numpy as np
import pytest

from auvsim import frames
from auvsim.calibration.kinematics import (
    TURN_MIN_DEGPS,
    candidate_xml,
    check_report,
    get_numeric,
    kinematics,
    set_numeric,
)
from auvsim.importers.recording import build_trajectory, write_dataset
from auvsim.vehicles.loader import MODELS_DIR, load_vehicle

SLOPE_M = -1.5


def _recording(path):
    t = np.arange(400.0)
    r = np.deg2rad(10.0) * np.sin(2 * np.pi * t / 100.0)  # rad/s
    yaw = np.deg2rad(10.0) * 100.0 / (2 * np.pi) * (1 - np.cos(2 * np.pi * t / 100.0))  # ∫ r dt
    u, v = np.full_like(t, 2.0), SLOPE_M * r + 0.01
    zeros = np.zeros_like(t)
    C = frames.euler_to_rotmat(zeros, zeros, yaw)
    v_ned = frames.apply(C, np.column_stack([u, v, zeros]))
    truth = {
        "time_s": t,
        "north": np.cumsum(v_ned[:, 0]),
        "east": np.cumsum(v_ned[:, 1]),
        "down": zeros + 10,
        "vn": v_ned[:, 0],
        "ve": v_ned[:, 1],
        "vd": v_ned[:, 2],
        "roll": zeros,
        "pitch": zeros,
        "yaw": yaw,
    }
    dvl = {"time_s": t, "vx": u, "vy": v, "vz": zeros}
    write_dataset(path, {"rec01": build_trajectory(dvl, truth)}, {"rec01": "train"}, {"name": "hand"})
    return t, np.rad2deg(r), v


def test_kinematics_of_a_hand_built_recording(tmp_path):
    t, r_deg, v = _recording(tmp_path / "rec.h5")
    k = kinematics(tmp_path / "rec.h5", "1")
    # yaw rate by central differences of the sampled yaw: the sine's amplitude, a few 0.1 % low
    ra = np.abs(r_deg)
    assert k["yaw_rate_abs_p50_p90_p99"] == pytest.approx(np.percentile(ra, [50, 90, 99]), rel=0.01, abs=0.02)
    assert k["sideslip_slope_m"] == pytest.approx(SLOPE_M, rel=0.01)
    assert k["turn_samples"] == pytest.approx(int((ra > TURN_MIN_DEGPS).sum()), abs=4)
    # sway acceleration: d/dt of v_b = −1.5 ṙ (ṙ = 10° · 2π/100 cos) plus the centripetal-free part
    vdot_y = np.gradient(v, t)
    assert k["vdot_b_std"][1] == pytest.approx(np.std(vdot_y), rel=0.02)
    assert k["vdot_b_std"][0] == pytest.approx(0.0, abs=1e-6) and k["vdot_b_std"][2] == pytest.approx(0.0, abs=1e-9)


def test_no_turns_means_no_slope(tmp_path):
    t = np.arange(100.0)
    zeros = np.zeros_like(t)
    truth = {
        "time_s": t,
        "north": 2 * t,
        "east": zeros,
        "down": zeros + 5,
        "vn": zeros + 2,
        "ve": zeros,
        "vd": zeros,
        "roll": zeros,
        "pitch": zeros,
        "yaw": zeros,
    }
    dvl = {"time_s": t, "vx": zeros + 2, "vy": zeros, "vz": zeros}
    write_dataset(tmp_path / "s.h5", {"s01": build_trajectory(dvl, truth)}, {"s01": "train"}, {"name": "hand"})
    with pytest.raises(ValueError, match="sideslip slope is undetermined"):
        kinematics(tmp_path / "s.h5")


def test_candidate_files_set_the_fitted_fields(tmp_path):
    base = (MODELS_DIR / "remus100_fossen" / "remus100_fossen.xml").read_text()
    r0 = get_numeric(base, "hydro_rudder")
    xml = candidate_xml(
        base, {"hydro_hull_sway_lift": 1.5, "rudder_area_scale": 2.0, "hydro_fin_rate_max_degps": 7.0}, r0
    )
    p = tmp_path / "cand.xml"
    p.write_text(xml)
    h = load_vehicle(p).hydro
    assert h["hydro_hull_sway_lift"] == 1.5 and h["hydro_fin_rate_max_degps"] == 7.0
    assert h["hydro_rudder"][0] == pytest.approx(2 * r0[0]) and h["hydro_rudder"][2] == r0[2]
    with pytest.raises(ValueError, match="expected one"):
        set_numeric(base, "hydro_nonexistent", 1.0)


def test_check_report_of_a_recording_against_itself(tmp_path):
    """A dataset checked against itself: zero error on every quantity with a nonzero sea value, NaN
    (not a crash) where the sea value is zero (this recording has no heave)."""
    _recording(tmp_path / "rec.h5")
    text, res = check_report(tmp_path / "rec.h5", tmp_path / "rec.h5", "1", "1", "cmd")
    errs = res["errors"]
    assert np.isnan(errs["vdot_b_z_std"])
    assert all(abs(e) < 1e-12 for k, e in errs.items() if k != "vdot_b_z_std")
    assert "| sideslip_slope_m |" in text and "Made by `cmd`" in text


def test_fit_cli_takes_one_grid_list_per_fitted_field(tmp_path, monkeypatch):
    """`fit --grid` takes one comma-separated list per field of GRID, in order (four for the
    per-fold refits); a wrong count is refused by the parser (exit 2)."""
    from auvsim.calibration import kinematics as km

    seen = {}

    def fake_fit(sea, train, check, vehicle, rudder0, grid=None):
        seen["grid"] = grid
        raise ValueError("stop here")

    monkeypatch.setattr(km, "fit", fake_fit)
    args = ["fit", "--sea", "x.h5", "--out", str(tmp_path), "--grid", "1.5,2", "0.9,1", "5,10", "0.5,1"]
    assert km.main(args) == 2  # the fake fit's ValueError, reported by name
    assert seen["grid"] == {
        "hydro_hull_sway_lift": (1.5, 2.0),
        "rudder_area_scale": (0.9, 1.0),
        "hydro_fin_rate_max_degps": (5.0, 10.0),
        "hydro_fin_drag_cd": (0.5, 1.0),
    }
    with pytest.raises(SystemExit) as exc:
        km.main(args[:-1])
    assert exc.value.code == 2
