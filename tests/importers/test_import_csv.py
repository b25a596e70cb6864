"""`auvsim import csv`: mappings with units, dropouts as data, the Snapir layout as a shipped mapping."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from auvsim.cli import main as auvsim
from auvsim.data.reader import open_dataset

SNAPIR = Path(__file__).resolve().parents[3] / "shared" / "data" / "snapir_akit"

MAPPING_SI = """
vehicle = "testveh"
[dvl]
time = ["t", "s"]
vx = ["u", "m/s"]
vy = ["v", "m/s"]
vz = ["w", "m/s"]
valid = ["lock", "1"]
[truth]
time = ["t", "s"]
north = ["n", "m"]
east = ["e", "m"]
down = ["d", "m"]
vn = ["vn", "m/s"]
ve = ["ve", "m/s"]
vd = ["vd", "m/s"]
roll = ["roll", "rad"]
pitch = ["pitch", "rad"]
yaw = ["yaw", "rad"]
"""


def _log(path: Path, scale=None, blank_rows=(), unlocked_rows=()):
    """A straight-and-turning run sampled at 1 Hz, one CSV with DVL and navigation columns.
    scale: {column: factor} writes that column in another unit."""
    t = np.arange(60.0)
    yaw = 0.02 * t
    vn, ve, vd = 1.5 * np.cos(yaw), 1.5 * np.sin(yaw), 0.0 * t
    cols = {
        "t": t,
        "u": np.full_like(t, 1.5),
        "v": 0 * t,
        "w": 0 * t,
        "lock": np.ones_like(t),
        "n": np.cumsum(vn),
        "e": np.cumsum(ve),
        "d": 10 + 0 * t,
        "vn": vn,
        "ve": ve,
        "vd": vd,
        "roll": 0 * t,
        "pitch": 0 * t,
        "yaw": yaw,
    }
    for k, f in (scale or {}).items():
        cols[k] = cols[k] * f
    rows = []
    for j in range(len(t)):
        vals = [f"{cols[k][j]:.10g}" for k in cols]
        if j in blank_rows:
            vals[1] = ""  # a blank DVL velocity: a dropout
        if j in unlocked_rows:
            vals[4] = "0"
        rows.append(",".join(vals))
    path.write_text(",".join(cols) + "\n" + "\n".join(rows) + "\n")
    return path


def test_dropouts_are_data_not_errors(tmp_path):
    log = _log(tmp_path / "run1.csv", blank_rows=(5,), unlocked_rows=(9, 10))
    (tmp_path / "m.toml").write_text(MAPPING_SI)
    out = tmp_path / "x.h5"
    assert auvsim(["import", "csv", str(log), "--mapping", str(tmp_path / "m.toml"), "--out", str(out)]) == 0
    with open_dataset(out) as ds:
        d = ds.load("run1")["dvl"]
        assert ds.has_labels
    lock = d["bottom_lock"].astype(bool)
    assert list(np.flatnonzero(~lock)) == [5, 9, 10]
    assert np.isnan(d["velocity_body_mps"][~lock]).all() and np.isfinite(d["velocity_body_mps"][lock]).all()
    # the labels of a steady turn at 1.5 m/s, 0.02 rad/s: sway vdot_b 0, inertial a_y = u r = 0.03 m/s²
    assert np.allclose(d["a_inertial_b_mps2"][2:-2, 1], 0.03, atol=2e-4)
    assert np.allclose(d["vdot_b_mps2"][2:-2], 0.0, atol=2e-4)


def test_units_convert_on_import(tmp_path):
    (tmp_path / "m.toml").write_text(MAPPING_SI)
    other = (
        MAPPING_SI.replace('["t", "s"]', '["t", "ms"]')
        .replace('["u", "m/s"]', '["u", "mm/s"]')
        .replace('["yaw", "rad"]', '["yaw", "deg"]')
        .replace('["n", "m"]', '["n", "cm"]')
        .replace('["vn", "m/s"]', '["vn", "knots"]')
    )
    (tmp_path / "m2.toml").write_text(other)
    (tmp_path / "si").mkdir()
    (tmp_path / "other").mkdir()
    a = _log(tmp_path / "si" / "run.csv")
    b = _log(
        tmp_path / "other" / "run.csv", scale={"t": 1e3, "u": 1e3, "yaw": 180 / np.pi, "n": 100.0, "vn": 3600 / 1852}
    )
    for src, m, out in ((a, "m.toml", "a.h5"), (b, "m2.toml", "b.h5")):
        assert auvsim(["import", "csv", str(src), "--mapping", str(tmp_path / m), "--out", str(tmp_path / out)]) == 0
    with h5py.File(tmp_path / "a.h5") as fa, h5py.File(tmp_path / "b.h5") as fb:
        for name in ("truth/euler_rad", "truth/pos_ned_m", "dvl/velocity_body_mps", "dvl/vdot_b_mps2", "dvl/time_s"):
            x, y = fa[f"trajectories/run/{name}"][()], fb[f"trajectories/run/{name}"][()]
            assert np.allclose(x, y, rtol=1e-8, atol=1e-9), name


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda m: m.replace('["u", "m/s"]', '["speed_u", "m/s"]'), "missing column(s) ['speed_u']"),
        (lambda m: m.replace('["u", "m/s"]', '["u", "furlong/s"]'), "unknown unit 'furlong/s' for a velocity"),
        (lambda m: m.replace("vx = ", "vq = "), "dvl.vq is not a field"),
        (lambda m: m.replace('roll = ["roll", "rad"]\n', ""), "lacks ['roll']"),
        (lambda m: m + "\n[extra\n", "not valid TOML"),
    ],
)
def test_bad_mappings_are_named_and_leave_no_file(tmp_path, capsys, edit, message):
    log = _log(tmp_path / "run.csv")
    (tmp_path / "m.toml").write_text(edit(MAPPING_SI))
    out = tmp_path / "x.h5"
    assert auvsim(["import", "csv", str(log), "--mapping", str(tmp_path / "m.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists() and not list(tmp_path.glob("*.partial"))


def test_truth_gap_is_an_error_naming_the_row(tmp_path, capsys):
    log = _log(tmp_path / "run.csv")
    lines = log.read_text().splitlines()
    cells = lines[8].split(",")
    cells[8] = ""  # vn blank in data row 8
    lines[8] = ",".join(cells)
    log.write_text("\n".join(lines) + "\n")
    (tmp_path / "m.toml").write_text(MAPPING_SI)
    assert (
        auvsim(["import", "csv", str(log), "--mapping", str(tmp_path / "m.toml"), "--out", str(tmp_path / "x.h5")]) == 2
    )
    assert "column 'vn' has NaN/inf/blank at data row(s) [8]" in capsys.readouterr().err


@pytest.mark.skipif(not SNAPIR.is_dir(), reason=f"{SNAPIR} (shared data) is not beside the repository")
def test_snapir_through_the_shipped_mapping_equals_import_snapir(tmp_path):
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    assert auvsim(["import", "snapir", "--root", str(SNAPIR), "--out", str(a), "--train", "1-2", "--test", "9"]) == 0
    assert (
        auvsim(
            ["import", "csv", str(SNAPIR), "--mapping", "snapir_akit", "--out", str(b), "--train", "1-2", "--test", "9"]
        )
        == 0
    )
    with h5py.File(a) as fa, h5py.File(b) as fb:
        assert sorted(fa["trajectories"]) == ["snapir01", "snapir02", "snapir09"]
        assert sorted(fb["trajectories"]) == ["Trajectory1", "Trajectory2", "Trajectory9"]
        for k in (1, 2, 9):
            ga, gb = fa[f"trajectories/snapir{k:02d}"], fb[f"trajectories/Trajectory{k}"]
            assert ga.attrs["split"] == gb.attrs["split"] == ("test" if k == 9 else "train")
            for grp in ("truth", "dvl"):
                assert sorted(ga[grp]) == sorted(gb[grp])
                for name in ga[grp]:
                    assert np.array_equal(ga[grp][name][()], gb[grp][name][()]), (k, grp, name)
