"""Snapir A-KIT importer on the real files (read from ../shared), and the generic CSV importer's errors."""

from pathlib import Path

import numpy as np
import pytest

from auvsim import frames
from auvsim.data.reader import open_dataset
from auvsim.data.windows import load_windows
from auvsim.importers.csv import import_recording
from auvsim.importers.mapping import load_mapping
from auvsim.importers.recording import RecordingError, lla_to_ned
from auvsim.importers.snapir import import_snapir

SNAPIR = Path(__file__).resolve().parents[3] / "shared" / "data" / "snapir_akit"
needs_data = pytest.mark.skipif(not SNAPIR.exists(), reason="Snapir data not found beside the repository")


@pytest.fixture(scope="module")
def sea(tmp_path_factory):
    out = tmp_path_factory.mktemp("sea") / "snapir.h5"
    import_snapir(SNAPIR, out)
    return open_dataset(out)


@needs_data
def test_import_all_ten_with_split(sea):
    assert sea.trajectories("train") == [f"snapir{k:02d}" for k in range(1, 8)]
    assert sea.trajectories("test") == ["snapir08", "snapir09", "snapir10"]
    d = sea.load("snapir01")
    assert d["dvl"]["time_s"].shape == (400,) and d["truth"]["q_nb"].shape == (400, 4)
    assert d["dvl"]["time_s"][-1] == pytest.approx(400.0)


@needs_data
def test_dvl_matches_rotated_navigation_velocity_on_straight_segments(sea):
    """DVL ≈ C_nbᵀ v_NED on straight, steady segments (|p| < 0.5, |q|, |r| < 0.3 deg/s,
    |v̇| < 0.03 m/s²). Measured here: RMS 0.021 (x), 0.047 (y), 0.018 (z) m/s over 671
    samples; the lateral residual is larger than the lab's 0.02 figure in two trajectories
    (1 and 8), so y is bounded at 0.06 and the median absolute residual at 0.02 m/s."""
    res = []
    for tid in sea.trajectories():
        d = sea.load(tid)
        tr, dv = d["truth"], d["dvl"]
        t = tr["time_s"]
        rates = np.rad2deg(np.gradient(np.unwrap(tr["euler_rad"], axis=0), t, axis=0))
        steady = (
            (np.abs(rates[:, 0]) < 0.5)
            & (np.abs(rates[:, 1:]) < 0.3).all(1)
            & (np.linalg.norm(tr["vdot_b_mps2"], axis=1) < 0.03)
        )
        res.append((dv["velocity_body_mps"] - tr["v_b_mps"])[steady])
    res = np.concatenate(res)
    rms = np.sqrt((res**2).mean(0))
    print(f"{len(res)} steady samples: RMS {rms.round(4)} m/s, median |e| {np.median(np.abs(res), 0).round(4)}")
    assert len(res) > 300
    assert rms[0] < 0.03 and rms[2] < 0.03 and rms[1] < 0.06
    assert np.median(np.abs(res), 0).max() < 0.02


@needs_data
def test_acceleration_labels_match_published_statistics(sea):
    vd, ai = [], []
    for tid in sea.trajectories():
        tr = sea.load(tid)["truth"]
        vd.append(tr["vdot_b_mps2"])
        ai.append(tr["a_inertial_b_mps2"])
    vd, ai = np.concatenate(vd), np.concatenate(ai)
    # README: per-axis std of d/dt(C_nbᵀ v_NED) 0.035–0.046 m/s² (horizontal), inertial about twice
    assert 0.03 < vd[:, 0].std() < 0.05 and 0.03 < vd[:, 1].std() < 0.05
    assert np.linalg.norm(ai.std(0)) > 1.7 * np.linalg.norm(vd.std(0))
    # the zero predictor's RMSE (the seed paper's zero-predictor figure, about 0.067 m/s²; per-vector here)
    assert np.sqrt((vd**2).sum(1).mean()) == pytest.approx(0.065, abs=0.01)


@needs_data
def test_windows_from_sea_data(sea):
    w = load_windows(sea, "test", 5, "vdot_b")
    assert len(w.y) == 3 * (400 - 4)


def test_lla_to_ned_small_offsets():
    lat0, lon0 = np.deg2rad(32.8), np.deg2rad(34.95)
    dlat = 100.0 / 6_371_000
    ned = lla_to_ned(
        np.array([lat0, lat0 + dlat, lat0]), np.array([lon0, lon0, lon0 + dlat]), np.array([-5.0, -5.0, -7.0])
    )
    assert ned[1, 0] == pytest.approx(100.0, rel=0.01) and abs(ned[1, 1]) < 1e-9
    assert ned[2, 1] == pytest.approx(100.0 * np.cos(lat0), rel=0.01)
    np.testing.assert_allclose(ned[:, 2], [5.0, 5.0, 7.0])


def _write(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(str(x) for x in r) for r in rows) + "\n")


DVL_COLUMNS = ["Time [s]", "DVL X [m/s]", "DVL Y [m/s]", "DVL Z [m/s]"]
GT_COLUMNS = [
    "Time [s]",
    "Longitude [rad]",
    "Latitude [rad]",
    "Altitude [m]",
    "V North [m/s]",
    "V East [m/s]",
    "V Down [m/s]",
    "Roll [rad]",
    "Pitch [rad]",
    "Yaw [rad]",
]


def import_csv(dvl_csv, truth_csv):
    """One recording in the Snapir layout through the shipped mapping."""
    return import_recording({"dvl": dvl_csv, "truth": truth_csv}, load_mapping("snapir_akit"))


def _fake(tmp_path, t_gt=None, nan_row=None, drop_col=None):
    t = np.arange(10.0) if t_gt is None else t_gt
    _write(tmp_path / "dvl.csv", DVL_COLUMNS, [[ti, 1.0, 0.0, 0.0] for ti in np.arange(10.0)])
    cols = [c for c in GT_COLUMNS if c != drop_col]
    rows = []
    for i, ti in enumerate(t):
        vals = {
            "Time [s]": ti,
            "Longitude [rad]": 0.6,
            "Latitude [rad]": 0.57,
            "Altitude [m]": -10.0,
            "V North [m/s]": 1.0,
            "V East [m/s]": 0.0,
            "V Down [m/s]": 0.0,
            "Roll [rad]": 0.0,
            "Pitch [rad]": 0.0,
            "Yaw [rad]": 0.0,
        }
        if nan_row == i:
            vals["V East [m/s]"] = "nan"
        rows.append([vals[c] for c in cols])
    _write(tmp_path / "gt.csv", cols, rows)
    return tmp_path / "dvl.csv", tmp_path / "gt.csv"


def test_generic_csv_importer_and_its_errors(tmp_path):
    d = import_csv(*_fake(tmp_path))
    np.testing.assert_allclose(d["dvl"]["v_b_mps"], np.tile([1.0, 0, 0], (10, 1)), atol=1e-12)
    np.testing.assert_allclose(d["truth"]["vdot_b_mps2"], 0, atol=1e-12)
    with pytest.raises(RecordingError, match=r"missing column\(s\) \['V North \[m/s\]'\]"):
        import_csv(*_fake(tmp_path, drop_col="V North [m/s]"))
    with pytest.raises(RecordingError, match=r"column 'V East \[m/s\]' has NaN/inf/blank at data row\(s\) \[4\]"):
        import_csv(*_fake(tmp_path, nan_row=3))
    t = np.arange(10.0)
    t[6] = 4.5
    with pytest.raises(RecordingError, match=r"not strictly increasing at data row\(s\) \[7\]"):
        import_csv(*_fake(tmp_path, t_gt=t))
    with pytest.raises(RecordingError, match="no such file"):
        import_csv(tmp_path / "none.csv", tmp_path / "gt.csv")


def test_heading_rotates_body_velocity(tmp_path):
    """C_nbᵀ v_NED with yaw 90°: northward motion is to port (−y) in the body frame."""
    dvl, gt = _fake(tmp_path)
    text = gt.read_text().splitlines()
    cols = text[0].split(",")
    yaw = cols.index("Yaw [rad]")
    lines = [text[0]] + [
        ",".join(v if i != yaw else str(np.pi / 2) for i, v in enumerate(r.split(","))) for r in text[1:]
    ]
    gt.write_text("\n".join(lines) + "\n")
    d = import_csv(dvl, gt)
    np.testing.assert_allclose(
        d["truth"]["v_b_mps"][0], frames.euler_to_rotmat(0, 0, np.pi / 2).T @ [1, 0, 0], atol=1e-12
    )
    np.testing.assert_allclose(d["truth"]["v_b_mps"][0], [0, -1, 0], atol=1e-12)


@needs_data
def test_sea_heave_acceleration_lies_in_the_wave_band(sea):
    """The finding behind the README's sim-to-real analysis: most heave-acceleration power
    at sea sits at periods of 4-8 s (waves), not at the shortest periods (noise)."""
    from auvsim.data.statistics import motion_statistics

    frac = motion_statistics(sea.path)["vdot_b_power_fraction"]
    assert frac["4-8 s"][2] > 0.5
    assert frac["2-4 s"][2] < frac["4-8 s"][2] / 3


@needs_data
def test_central_difference_labels_reproduce_the_imported_sea_labels(sea):
    """Labels recomputed from the stored truth (auvsim.data.labels) equal those the importer stored:
    on the sea data the two must agree, for both definitions."""
    from auvsim.data.labels import central_difference_labels

    for tid in ("snapir01", "snapir09"):
        both = sea.load(tid, groups=("dvl", "truth"))
        d = both["dvl"]
        for label, key in (("vdot_b", "vdot_b_mps2"), ("a_inertial_b", "a_inertial_b_mps2")):
            np.testing.assert_allclose(
                central_difference_labels(both["truth"], label, d["time_s"]), d[key], rtol=1e-9, atol=1e-12
            )
