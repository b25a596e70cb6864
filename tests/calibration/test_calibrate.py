"""DVL calibration: injected errors recovered from synthetic data, the Snapir latency, bad input."""

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from auvsim.calibration.dvl import CalibrationError, calibrate, main, select_ids
from auvsim.data import generate as datagen
from auvsim.data.config import load_preset, load_toml, validate_config
from auvsim.importers.snapir import import_snapir

SNAPIR = Path(__file__).resolve().parents[3] / "shared" / "data" / "snapir_akit"
needs_data = pytest.mark.skipif(not SNAPIR.exists(), reason="Snapir data not found beside the repository")

INJECTED = {
    "latency_s": -1.3,
    "lever_arm_m": [-1.2, 0.1, 0.3],
    "misalignment_rpy_deg": [0.0, 0.5, 1.5],
    "scale_factor": 0.004,
    "horizontal_noise_mps": 0.03,
}


@pytest.fixture(scope="module")
def injected(tmp_path_factory):
    d = tmp_path_factory.mktemp("cal")
    cfg = {
        "name": "inject",
        "dataset": {"trajectories": 3, "duration_s": 300.0, "seed": 3, "vehicle": "snapir_a18d", "batch_size": 3},
        "mission": {
            "speed_mps": [1.5, 2.5],
            "depth_m": [8.0, 25.0],
            "segment_s": [20.0, 60.0],
            "maneuvers": ["heading_change", "zigzag", "dive", "climb", "turn"],
        },
        "seabed": {"kind": "flat", "depth_m": 60.0, "size_m": 4000.0},
        "dvl": dict(INJECTED),
    }
    datagen.generate(cfg, d / "inj.h5", progress=False)
    res = calibrate(d / "inj.h5", d / "out")
    return d, res


def test_aligning_removes_the_latency_the_calibration_then_finds_none(injected, tmp_path):
    """auvsim align on a generated file, by its known latency and by its calibration: calibrating the
    aligned copy finds a latency of 0 within the bar, the other terms unchanged (the lever arm is not
    corrected by the alignment)."""
    from auvsim.importers.align import align_dataset

    d, r = injected
    known = align_dataset(d / "inj.h5", tmp_path / "known.h5", known_latency=True)
    assert list(known["latency_s"].values()) == pytest.approx([-1.3] * 3, abs=1e-9)
    align_dataset(d / "inj.h5", tmp_path / "cal.h5", d / "out" / "calibration.json")
    for name in ("known.h5", "cal.h5"):
        again = calibrate(tmp_path / name, tmp_path / f"out_{name}")
        assert again["latency_s"]["value"] == pytest.approx(0.0, abs=0.1), name
        np.testing.assert_allclose(again["lever_arm_m"]["value"][:2], r["lever_arm_m"]["value"][:2], atol=0.1)
        assert again["scale_factor"]["value"] == pytest.approx(r["scale_factor"]["value"], abs=0.002)


def test_injected_errors_are_recovered(injected):
    """Latency ±0.1 s, lever arm x, y ±0.1 m and z ±0.2 m, yaw and pitch misalignment ±0.2°,
    scale ±0.002, noise ±20 % (Janus 0.03 m/s horizontal: z = 0.408 × 0.03)."""
    _, r = injected
    assert r["latency_s"]["value"] == pytest.approx(-1.3, abs=0.1)
    lx, ly, lz = r["lever_arm_m"]["value"]
    assert (
        lx == pytest.approx(-1.2, abs=0.1) and ly == pytest.approx(0.1, abs=0.1) and lz == pytest.approx(0.3, abs=0.2)
    )
    _, pitch, yaw = r["misalignment_rpy_deg"]["value"]
    assert pitch == pytest.approx(0.5, abs=0.2) and yaw == pytest.approx(1.5, abs=0.2)
    assert r["scale_factor"]["value"] == pytest.approx(0.004, abs=0.002)
    sz = 0.03 * np.sqrt(2) * 0.5 / (2 * np.cos(np.radians(30)))
    np.testing.assert_allclose(r["noise_mps"]["value"], [0.03, 0.03, sz], rtol=0.2)
    assert all(r["noise_mps"]["white"])  # the injected noise is white


def test_outputs_have_the_stated_keys_and_the_toml_generates(injected):
    d, _ = injected
    out = d / "out"
    cal = json.loads((out / "calibration.json").read_text())
    assert list(cal) == [
        "latency_s",
        "lever_arm_m",
        "misalignment_rpy_deg",
        "scale_factor",
        "noise_mps",
        "per_trajectory",
        "data",
    ]
    assert cal["data"] == str(d / "inj.h5")
    # each entry names the DVL data it was fitted on (auvsim align checks it)
    assert all(len(p["dvl_fingerprint"]) == 16 for p in cal["per_trajectory"])
    assert len(cal["per_trajectory"]) == 3 and cal["per_trajectory"][0]["lock"]["bottom_lock_fraction"] > 0.9
    report = (out / "report.md").read_text()
    for fig in ("fit_vs_latency.png", "residuals.png", "residual_vs_yaw_rate.png"):
        assert (out / fig).stat().st_size > 10_000 and f"]({fig})" in report
    # dvl.toml is a [dvl] section that the generator accepts, carrying the fitted values
    cfg = load_preset("quick")
    cfg["dvl"] = load_toml(out / "dvl.toml")["dvl"]
    validate_config(cfg)
    assert cfg["dvl"]["latency_s"] == pytest.approx(-1.3, abs=0.1)


def test_a_term_the_data_cannot_determine_is_not_a_number(tmp_path):
    """Straight runs only: no rotation, so no lever arm; it is reported as null with a note."""
    cfg = {
        "dataset": {"trajectories": 2, "duration_s": 200.0, "seed": 1, "vehicle": "snapir_a18d", "batch_size": 2},
        "mission": {"maneuvers": ["straight"], "depth_m": [10.0, 10.0]},
        "seabed": {"kind": "flat", "depth_m": 60.0, "size_m": 4000.0},
        "current": {"speed_mps": [0.0, 0.0], "sigma_mps": 0.0},
        "dvl": {"latency_s": -1.0, "lever_arm_m": [-1.5, 0.0, 0.0]},
    }
    datagen.generate(cfg, tmp_path / "s.h5", progress=False)
    r = calibrate(tmp_path / "s.h5", tmp_path / "out")
    assert None in r["lever_arm_m"]["value"] and "note" in r["lever_arm_m"]
    assert r["misalignment_rpy_deg"]["value"][0] is None  # roll: no sway/heave velocity to see it


@needs_data
def test_snapir_latency_is_where_the_shift_measurement_puts_it(tmp_path):
    """The timing measured on the Snapir data (shared/REFERENCES.md, section 7): best INS shift 1.5 s on 1-4 and 7, 0.5 s on 5 and 6, i.e. latency −1.5 / −0.5 s."""
    import_snapir(SNAPIR, tmp_path / "snapir.h5", train="1-7", test="")
    r = calibrate(tmp_path / "snapir.h5", tmp_path / "out", trajectories="1-7")
    lat = {p["trajectory"]: p["latency_s"]["value"] for p in r["per_trajectory"]}
    for k in (1, 2, 3, 4, 7):
        assert lat[f"snapir{k:02d}"] == pytest.approx(-1.5, abs=0.2)
    for k in (5, 6):
        assert lat[f"snapir{k:02d}"] == pytest.approx(-0.5, abs=0.2)
    assert r["lever_arm_m"]["value"][0] == pytest.approx(-1.8, abs=0.2)  # the lateral residual's −1.8 m × r
    assert r["_wall_s"] < 30


def test_bad_input_is_named(tmp_path, injected, capsys):
    d, _ = injected
    with pytest.raises(CalibrationError, match="no trajectory numbered 9"):
        select_ids(["000000", "000001"], "1,9")
    with pytest.raises(CalibrationError, match="neither a trajectory id"):
        select_ids(["000000"], "abc")
    # NaN-only DVL
    bad = tmp_path / "nan.h5"
    bad.write_bytes((d / "inj.h5").read_bytes())
    with h5py.File(bad, "r+") as f:
        for g in f["trajectories"].values():
            g["dvl/velocity_body_mps"][...] = np.nan
    with pytest.raises(CalibrationError, match="0 usable DVL pings"):
        calibrate(bad, tmp_path / "o1")
    # no reference velocity
    noref = tmp_path / "noref.h5"
    noref.write_bytes((d / "inj.h5").read_bytes())
    with h5py.File(noref, "r+") as f:
        for g in f["trajectories"].values():
            del g["truth/v_b_mps"]
    with pytest.raises(CalibrationError, match="no reference velocity"):
        calibrate(noref, tmp_path / "o2")
    # too short
    cfg = {
        "dataset": {"trajectories": 1, "duration_s": 30.0, "vehicle": "snapir_a18d"},
        "seabed": {"kind": "flat", "depth_m": 60.0, "size_m": 4000.0},
    }
    datagen.generate(cfg, tmp_path / "short.h5", progress=False)
    with pytest.raises(CalibrationError, match="the fit needs at least"):
        calibrate(tmp_path / "short.h5", tmp_path / "o3")
    # the command line: exit 2, one line, no traceback
    assert main(["--data", str(tmp_path / "missing.h5"), "--out", str(tmp_path / "o4")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("auvsim calibrate: error:") and "Traceback" not in err
    assert main(["--data", str(d / "inj.h5"), "--trajectories", "7", "--out", str(tmp_path / "o5")]) == 2
