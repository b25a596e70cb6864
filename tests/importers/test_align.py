"""`auvsim align`: a recording whose DVL leads its reference by a known latency, calibrated and aligned,
reads the reference's body velocity at its own stamps again (to the noise); labels, the raw file and
the time base are kept; a calibration of other data is refused by name."""

from __future__ import annotations

import hashlib
import json
import logging

import numpy as np
import pytest

from auvsim.calibration.dvl import calibrate
from auvsim.data.reader import open_dataset
from auvsim.importers.align import AlignError, align_dataset, main, shift_readings
from tests.helpers_recording import body_velocity, write_recording

LATENCIES = {"rec01": -1.5, "rec02": -0.6, "rec03": 0.0}
NOISE = 0.005  # m/s, the recording's white noise per axis


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    d = tmp_path_factory.mktemp("align")
    write_recording(d / "rec.h5", LATENCIES)
    calibrate(d / "rec.h5", d / "cal")
    return d


def _sha(p):
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _rms_error(path, tid):
    with open_dataset(path) as ds:
        d = ds.load(tid, groups=("dvl",))["dvl"]
    ok = np.isfinite(d["velocity_body_mps"]).all(1)
    return np.sqrt(np.mean((d["velocity_body_mps"][ok] - body_velocity(d["time_s"][ok])) ** 2)), d


def test_aligned_dvl_reads_the_reference_at_its_stamps(calibrated, tmp_path):
    raw = calibrated / "rec.h5"
    before = _sha(raw)
    res = align_dataset(raw, tmp_path / "al.h5", calibrated / "cal" / "calibration.json")
    assert _sha(raw) == before  # the raw file is untouched
    for tid, tau in LATENCIES.items():
        assert res["latency_s"][tid] == pytest.approx(tau, abs=0.03)
        assert res["latency_from"][tid] == "per_trajectory"
        err_raw, _ = _rms_error(raw, tid)
        err, d = _rms_error(tmp_path / "al.h5", tid)
        # interpolating two white-noise readings: between 1/√2 and 1 of the noise, plus the fit's
        # residual latency error (≤ 0.03 s × ≤ 0.05 m/s² here)
        assert err < 1.1 * NOISE, tid
        if tau != 0.0:
            assert err_raw > 2.5 * NOISE, tid  # the lead dominates the raw error
        # a lead (τ < 0): the first ⌈|τ|⌉ stamps have no reading on both sides; a lag: the last
        # one. Invalid, not extrapolated
        tau_fit = res["latency_s"][tid]
        lost = slice(0, int(np.ceil(-tau_fit))) if tau_fit < 0 else slice(-1, None)
        assert not d["bottom_lock"][lost].any() and np.isnan(d["velocity_body_mps"][lost]).all()
        assert d["bottom_lock"][3:-3].all()
        np.testing.assert_array_equal(d["measured_at_s"], d["time_s"])
    with open_dataset(raw) as a, open_dataset(tmp_path / "al.h5") as b:
        rec = json.loads(b.file.attrs["alignment"])
        assert rec["source_sha256"] == before and rec["calibration"].endswith("calibration.json")
        assert b.attrs("rec01")["dvl_latency_corrected_s"] == pytest.approx(-1.5, abs=0.03)
        for tid in LATENCIES:
            da, db = a.load(tid), b.load(tid)
            np.testing.assert_array_equal(da["truth"]["vdot_b_mps2"], db["truth"]["vdot_b_mps2"])
            for k in ("time_s", "vdot_b_mps2", "a_inertial_b_mps2", "v_b_mps"):
                np.testing.assert_array_equal(da["dvl"][k], db["dvl"][k])


def test_a_whole_number_of_intervals_moves_readings_exactly():
    t = np.arange(10.0)
    v = np.column_stack([t * 10, t * 100, -t])
    lock = np.ones(10, np.uint8)
    lock[4] = 0
    out = shift_readings(t, -2.0, {"velocity_body_mps": v, "bottom_lock": lock})
    # a lead of 2 s: the ping stamped t − 2 measured the instant t
    expected = v[:-2].copy()
    expected[4] = np.nan  # ping 4 had no lock: no velocity
    np.testing.assert_array_equal(out["velocity_body_mps"][2:], expected)
    assert np.isnan(out["velocity_body_mps"][:2]).all()
    np.testing.assert_array_equal(out["bottom_lock"], [0, 0, 1, 1, 1, 1, 0, 1, 1, 1])
    # a lag of 0.5 s: the instant t lies half-way between the pings stamped t and t + 1
    half = shift_readings(t, 0.5, {"velocity_body_mps": v, "bottom_lock": np.ones(10, np.uint8)})
    np.testing.assert_allclose(half["velocity_body_mps"][:-1], 0.5 * (v[:-1] + v[1:]))
    assert np.isnan(half["velocity_body_mps"][-1]).all()


def test_a_calibration_of_other_data_is_refused(calibrated, tmp_path):
    other = tmp_path / "other.h5"
    write_recording(other, {"rec01": -1.0, "rec02": -1.0}, n=200)
    with pytest.raises(AlignError, match="trajectory rec01 was calibrated on other DVL data"):
        align_dataset(other, tmp_path / "x.h5", calibrated / "cal" / "calibration.json")
    write_recording(tmp_path / "named.h5", {"dive7": -1.0}, n=200)
    with pytest.raises(AlignError, match="a calibration of another dataset"):
        align_dataset(tmp_path / "named.h5", tmp_path / "x.h5", calibrated / "cal" / "calibration.json")
    assert not (tmp_path / "x.h5").exists() and not (tmp_path / "x.h5.partial").exists()


def test_a_trajectory_without_its_own_entry_takes_the_pooled_latency(calibrated, tmp_path, caplog):
    cal = json.loads((calibrated / "cal" / "calibration.json").read_text())
    cal["per_trajectory"] = [p for p in cal["per_trajectory"] if p["trajectory"] != "rec02"]
    (tmp_path / "cal.json").write_text(json.dumps(cal))
    with caplog.at_level(logging.WARNING):
        res = align_dataset(calibrated / "rec.h5", tmp_path / "al.h5", tmp_path / "cal.json")
    assert res["latency_from"]["rec02"] == "pooled" and res["latency_s"]["rec02"] == cal["latency_s"]["value"]
    assert "rec02" in caplog.text and "pooled" in caplog.text


def test_command_line_errors_are_named(calibrated, tmp_path, capsys):
    raw, cal = str(calibrated / "rec.h5"), str(calibrated / "cal" / "calibration.json")
    assert main(["--data", raw, "--calibration", cal, "--out", str(tmp_path / "a.h5")]) == 0
    assert main(["--data", str(tmp_path / "a.h5"), "--calibration", cal, "--out", str(tmp_path / "b.h5")]) == 2
    assert "already aligned" in capsys.readouterr().err
    assert main(["--data", raw, "--calibration", cal, "--out", str(tmp_path / "a.h5")]) == 2
    assert "exists" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{not json")
    assert main(["--data", raw, "--calibration", str(tmp_path / "bad.json"), "--out", str(tmp_path / "c.h5")]) == 2
    assert "not a readable calibration.json" in capsys.readouterr().err
    assert main(["--data", raw, "--out", str(tmp_path / "c.h5")]) == 2
    assert "either a calibration" in capsys.readouterr().err
