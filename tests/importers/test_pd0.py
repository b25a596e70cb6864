"""PD0 reading against dolfyn (MHKiT) on the shared RDI files, messy files, and `auvsim import pd0`.

The .nc files beside the PD0 files are dolfyn's own readings (its first 100
ensembles). Whole-file counts and end times below are MHKiT 1.1.2's
`dolfyn.read` of the same files (run on 2026-12-14); with mhkit installed,
test_equals_live_dolfyn repeats the comparison on every ensemble.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import h5py
import numpy as np
import pytest

from auvsim.cli import main as auvsim
from auvsim.data.reader import DatasetError, open_dataset
from auvsim.data.windows import load_windows
from auvsim.importers.pd0 import INST_TO_DVL_DOWN, attitude_matrix, beam_validity, bottom_velocity_instrument
from auvsim.importers.pd0_format import PD0Error, beam_to_instrument, read_pd0
from auvsim.importers.pd0_writer import encode_ensemble, pd0_bytes

PD0 = Path(__file__).resolve().parents[3] / "shared" / "data" / "pd0"
pytestmark = pytest.mark.skipif(not PD0.is_dir(), reason=f"{PD0} (shared data) is not beside the repository")

#: MHKiT 1.1.2 dolfyn.read: (ensembles, first number, last number, last time as Unix s)
DOLFYN_WHOLE = {
    "RDI_withBT.000": (1721, 1, 1721, 1495629193.4),
    "vmdas01_wh.ENX": (3713, 1, 3713, 1597823868.01),
    "RDI_7f79.000": (60, 1, 60, 1363680059.0),
}


@pytest.fixture(scope="module")
def bt_reading():
    return read_pd0(PD0 / "RDI_withBT.000")


@pytest.fixture(scope="module")
def golden():
    with h5py.File(PD0 / "RDI_withBT.nc") as h:
        return {k: h[k][()] for k in h if isinstance(h[k], h5py.Dataset)}


def test_bottom_track_equals_dolfyn_golden(bt_reading, golden):
    r, g = bt_reading, golden
    J = len(g["number"])
    assert np.array_equal(r.number[:J], g["number"])
    assert np.array_equal(r.clock_unix_s[:J], g["time"])
    for name in ("vel_bt", "dist_bt"):
        ours = {"vel_bt": r.bt_velocity_mps, "dist_bt": r.bt_range_m}[name][:J]
        assert ours.dtype == g[name].dtype == np.float32
        assert np.array_equal(ours, g[name].T), name
    assert np.array_equal(r.bt_correlation[:J], g["corr_bt"].T)
    assert np.array_equal(r.bt_percent_good[:J], g["prcnt_gd_bt"].T)
    assert np.array_equal(r.bt_amplitude[:J], g["amp_bt"].T)
    for a, b in (("heading", r.heading_deg), ("pitch", r.pitch_deg), ("roll", r.roll_deg)):
        assert np.array_equal(b[:J], g[a]), a
    assert set(r.coord_sys) == {"earth"}
    assert (r.beam_angle_deg, r.beam_pattern, r.orientation, r.serial_number) == (20.0, "convex", "down", 18655)


def test_vmdas_leaders_equal_dolfyn_golden():
    r = read_pd0(PD0 / "vmdas01_wh.ENX")
    with h5py.File(PD0 / "vmdas01_wh.nc") as h:
        J = h["number"].shape[0]
        assert np.array_equal(r.number[:J], h["number"][()])
        assert np.allclose(r.clock_unix_s[:J], h["time"][()], rtol=0, atol=1e-6)
        # the golden file holds headings wrapped to [-180, 180)
        assert np.allclose((r.heading_deg[:J] - h["heading"][()] + 180) % 360 - 180, 0, atol=1e-4)
        assert np.array_equal(r.pitch_deg[:J], h["pitch"][()])
        assert np.array_equal(r.roll_deg[:J], h["roll"][()])
    assert not r.has_bottom_track.any()


@pytest.mark.parametrize("name", sorted(DOLFYN_WHOLE))
def test_whole_file_counts_and_times_equal_dolfyn(name):
    r = read_pd0(PD0 / name)
    n, first, last, t_end = DOLFYN_WHOLE[name]
    assert (len(r), r.number[0], r.number[-1]) == (n, first, last)
    assert r.time_source == "clock"
    assert abs(r.clock_unix_s[-1] - t_end) < 1e-3
    assert np.all(np.diff(r.time_s) >= 0) and r.time_s[0] == 0


@pytest.mark.skipif(
    importlib.util.find_spec("mhkit") is None,
    reason="mhkit (dolfyn) not installed: the golden .nc files and DOLFYN_WHOLE stand in for it",
)
@pytest.mark.parametrize("name", sorted(DOLFYN_WHOLE))
def test_equals_live_dolfyn(name):
    from mhkit import dolfyn

    ds = dolfyn.read(str(PD0 / name))
    r = read_pd0(PD0 / name)
    t = ds["time"].values.astype("datetime64[ns]").astype(np.int64) / 1e9
    assert np.allclose(t, r.clock_unix_s, rtol=0, atol=1e-6)
    assert np.array_equal(ds["number"].values, r.number)
    if "vel_bt" in ds:
        assert np.array_equal(ds["vel_bt"].values.T, r.bt_velocity_mps)
        assert np.array_equal(ds["dist_bt"].values.T, r.bt_range_m)
        dolfyn.rotate2(ds, "inst")  # earth -> instrument, dolfyn's way
        ok = ~r.bt_velocity_bad[:, :3].any(axis=1)
        ours = bottom_velocity_instrument(r, beam_validity(r))
        assert np.allclose(ours[ok], ds["vel_bt"].values[:3, ok].T, atol=1e-5)


def test_frames_match_dolfyn(bt_reading, golden):
    """Janus beam matrix and the earth -> instrument attitude matrix against dolfyn's."""
    assert np.allclose(beam_to_instrument(20.0, "convex"), golden["beam2inst_orientmat"], atol=1e-6)
    A = attitude_matrix(golden["heading"], golden["pitch"], golden["roll"])
    assert np.allclose(A, golden["orientmat"].transpose(2, 0, 1), atol=1e-6)
    # the first 100 ensembles have no bottom lock: the velocity wiring is checked on the whole file
    r = bt_reading
    v = bottom_velocity_instrument(r, beam_validity(r))
    ok = ~r.bt_velocity_bad[:, :3].any(axis=1)
    A = attitude_matrix(r.heading_deg, r.pitch_deg, r.roll_deg)
    expect = np.einsum("jab,jb->ja", A, r.bt_velocity_mps[:, :3].astype(float))
    assert ok.sum() > 800
    assert np.allclose(v[ok], expect[ok], atol=1e-6)
    assert np.isnan(v[~ok]).all()


def test_bad_values_never_become_velocities(tmp_path):
    out = tmp_path / "bt.h5"
    assert auvsim(["import", "pd0", str(PD0 / "RDI_withBT.000"), "--out", str(out)]) == 0
    r = read_pd0(PD0 / "RDI_withBT.000")
    with open_dataset(out) as ds:
        (tid,) = ds.trajectories()
        d = ds.load(tid)["dvl"]
        assert not ds.has_labels
        with pytest.raises(DatasetError, match="DVL data only"):
            load_windows(ds, "train", 3, "vdot_b", label_source="stored")
    bad = r.bt_velocity_bad[:, :3].any(axis=1)
    assert bad.sum() > 100
    assert np.isnan(d["velocity_dvl_mps"][bad]).all() and (d["bottom_lock"][bad] == 0).all()
    assert np.isfinite(d["velocity_dvl_mps"][~bad]).all()
    assert np.nanmax(np.abs(d["velocity_dvl_mps"])) < 5.0
    assert np.array_equal(d["time_s"], r.clock_unix_s - r.clock_unix_s[0])
    # dolfyn's valid range 0 -> invalid beam, NaN slant range
    assert np.isnan(d["beam_range_m"][r.bt_range_m == 0]).all()


# ----------------------------------------------------------------- messy files (written here)
def _track(J=40, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(J) * 1.0
    v_dvl = np.column_stack([1.5 + 0.1 * np.sin(t / 5), 0.2 * np.cos(t / 7), 0.05 * rng.standard_normal(J)])
    U = np.linalg.inv(beam_to_instrument(30.0))[:, :3]
    beams = -(v_dvl @ INST_TO_DVL_DOWN) @ U.T  # bottom relative to the instrument, along RDI beams
    return t, v_dvl, beams, np.full((J, 4), 25.0)


def test_beam_coordinates_round_trip_with_three_beams(tmp_path):
    t, v_dvl, beams, rng = _track()
    beams[5, 2] = np.nan  # one beam lost: a 3-beam solution
    beams[9, :2] = np.nan  # two lost: no solution
    f = tmp_path / "a.000"
    f.write_bytes(pd0_bytes(t, beams, rng, "beam", 30.0))
    r = read_pd0(f)
    valid = beam_validity(r)
    assert valid.sum(axis=1)[5] == 3 and valid.sum(axis=1)[9] == 2
    v = -bottom_velocity_instrument(r, valid) @ INST_TO_DVL_DOWN.T
    ok = np.ones(len(t), bool)
    ok[9] = False
    assert np.abs(v[ok] - v_dvl[ok]).max() < 2e-3  # 1 mm/s quantisation per beam
    assert np.isnan(v[9]).all()


def test_unusable_clock_falls_back_to_ensemble_numbers(tmp_path):
    t, _, beams, rng = _track()
    f = tmp_path / "clock.000"
    f.write_bytes(pd0_bytes(t, beams, rng, bad_clock=[3, 17], tpp_s=1.0))
    r = read_pd0(f)
    assert len(r) == len(t) and r.time_source == "ensemble_number"
    assert np.allclose(r.time_s, t)
    assert any("ensemble numbers" in n for n in r.notes)
    assert r.start_time_utc.startswith("2026-06-08T10:00:00")


def test_partial_last_ensemble_garbage_and_bad_checksum_are_skipped(tmp_path):
    t, _, beams, rng = _track()
    data = bytearray(pd0_bytes(t, beams, rng))
    size = len(data) // len(t)
    corrupt = 10 * size + 30
    data[corrupt] ^= 0xFF  # ensemble 10: checksum fails
    data[20 * size : 20 * size] = b"\x00garbage\x7f\x7f\x01"  # bytes between ensembles 19 and 20
    data = data[: -size // 2]  # the last ensemble cut in half
    f = tmp_path / "messy.000"
    f.write_bytes(bytes(data))
    r = read_pd0(f)
    assert len(r) == len(t) - 2
    assert 11 not in r.number and 40 not in r.number and r.n_bad_checksum >= 1
    assert any("incomplete" in n for n in r.notes) and any("checksum" in n for n in r.notes)


def test_configuration_change_mid_file(tmp_path):
    t, v_dvl, beams, rng = _track()
    inst = -(v_dvl @ INST_TO_DVL_DOWN)  # bottom velocity, instrument frame
    inst4 = np.column_stack([inst, np.zeros(len(t))])
    a = pd0_bytes(t[:20], beams[:20], rng[:20], "beam")
    b = pd0_bytes(t[20:], inst4[20:], rng[20:], "inst", numbers=np.arange(21, 41), tpp_s=1.0)
    f = tmp_path / "cfg.000"
    f.write_bytes(a + b)
    r = read_pd0(f)
    assert list(r.coord_sys[:20]) == ["beam"] * 20 and list(r.coord_sys[20:]) == ["inst"] * 20
    assert any("configuration changes" in n for n in r.notes)
    v = -bottom_velocity_instrument(r, beam_validity(r)) @ INST_TO_DVL_DOWN.T
    assert np.abs(v - v_dvl).max() < 2e-3
    assert np.allclose(r.time_s, t)


# ----------------------------------------------------------------- refusals
@pytest.mark.parametrize(
    "case, message",
    [
        ("truncated", "truncated before its first complete ensemble"),
        ("other_format", "another format"),
        ("vmdas", "no bottom-track data"),
        ("beam_profile", "no bottom-track data"),
        ("missing", "no such file"),
    ],
)
def test_refusals_are_named_and_leave_no_file(tmp_path, capsys, case, message):
    t, _, beams, rng = _track()
    src = {
        "vmdas": PD0 / "vmdas01_wh.ENX",
        "beam_profile": PD0 / "RDI_7f79.000",
        "other_format": PD0 / "RDI_withBT.nc",
        "missing": tmp_path / "nope.000",
    }.get(case)
    if case == "truncated":
        src = tmp_path / "cut.000"
        src.write_bytes(pd0_bytes(t, beams, rng)[:100])
    out = tmp_path / "x.h5"
    assert auvsim(["import", "pd0", str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists() and not list(tmp_path.glob("*.partial"))


def test_encode_ensemble_checksum():
    e = encode_ensemble([b"\x00\x00" + bytes(57)])
    assert e[:2] == b"\x7f\x7f" and int.from_bytes(e[2:4], "little") == len(e) - 2
    assert int.from_bytes(e[-2:], "little") == sum(e[:-2]) & 0xFFFF


def test_import_with_reference_navigation(tmp_path):
    """The vehicle's velocity is the negative of the stored bottom velocity (RDI's bottom-track convention): a file
    written from a known forward motion imports as that motion, with labels from the reference."""
    t, v_dvl, beams, rng = _track(J=80)
    (tmp_path / "run.000").write_bytes(pd0_bytes(t, beams, rng, "beam", 30.0))
    nav = np.column_stack(
        [t, np.cumsum(v_dvl[:, 0]), np.cumsum(v_dvl[:, 1]), 10 + np.cumsum(v_dvl[:, 2]), v_dvl, np.zeros((len(t), 3))]
    )
    np.savetxt(
        tmp_path / "nav.csv",
        nav,
        delimiter=",",
        comments="",
        fmt="%.10g",
        header="t_s,north_m,east_m,down_m,vn_mps,ve_mps,vd_mps,roll_deg,pitch_deg,yaw_deg",
    )
    from auvsim.importers.pd0_writer import NAV_MAPPING

    (tmp_path / "nav.toml").write_text(NAV_MAPPING)
    out = tmp_path / "x.h5"
    assert (
        auvsim(
            [
                "import",
                "pd0",
                str(tmp_path / "run.000"),
                "--reference",
                str(tmp_path / "nav.csv"),
                "--mapping",
                str(tmp_path / "nav.toml"),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    with open_dataset(out) as ds:
        assert ds.has_labels
        d = ds.load("run")["dvl"]
        w = load_windows(ds, "train", 3, "vdot_b", label_source="stored")
    assert np.abs(d["velocity_dvl_mps"] - v_dvl).max() < 2e-3
    assert np.abs(d["v_b_mps"] - v_dvl).max() < 1e-9
    expect = np.gradient(v_dvl, t, axis=0)
    assert np.abs(d["vdot_b_mps2"] - expect).max() < 1e-6
    assert len(w.y) == len(t) - 2


def _patch_heading(data: bytearray, k: int, heading_hundredths: int) -> None:
    """Set ensemble k's variable-leader heading (bytes 18-19) and fix its checksum."""
    from auvsim.importers.pd0_format import VARIABLE_LEADER, _scan

    start, length = _scan(np.frombuffer(bytes(data), np.uint8))[0][k]
    for j in range(data[start + 5]):
        off = start + (data[start + 6 + 2 * j] | (data[start + 7 + 2 * j] << 8))
        if (data[off] | (data[off + 1] << 8)) == VARIABLE_LEADER:
            data[off + 18 : off + 20] = heading_hundredths.to_bytes(2, "little")
    ck = sum(data[start : start + length]) & 0xFFFF
    data[start + length : start + length + 2] = ck.to_bytes(2, "little")


def test_undefined_values_and_repeated_ensembles_are_dropped_by_name(tmp_path):
    t, _, beams, rng = _track()
    data = bytearray(pd0_bytes(t, beams, rng))
    size = len(data) // len(t)
    _patch_heading(data, 7, 40000)  # 400.00 deg: not a heading
    data[12 * size : 12 * size] = data[12 * size : 13 * size]  # ensemble 12 written twice
    f = tmp_path / "odd.000"
    f.write_bytes(bytes(data))
    r = read_pd0(f)
    assert len(r) == len(t) - 1 and 8 not in r.number  # ensemble numbers start at 1
    assert list(r.number).count(13) == 1
    assert any("do not define" in n or "does not define" in n for n in r.notes)
    assert any("heading >= 360" in n for n in r.notes) and any("repeated" in n for n in r.notes)


@pytest.mark.parametrize("pattern", [b"\x7f", b"\x7f\x7f\x06\x00", b"\x7f\x7f\xff\xff"])
def test_adversarial_bytes_are_scanned_in_linear_time(tmp_path, pattern):
    """8 MB of 7F 7F headers: every byte a candidate with a long claimed length (quadratic for a
    scan that sums each candidate's bytes: hours); refused by name within the bound."""
    import time

    f = tmp_path / "junk.000"
    f.write_bytes(pattern * (8_000_000 // len(pattern)))
    t0 = time.perf_counter()
    with pytest.raises(PD0Error, match="another format"):
        read_pd0(f)
    assert time.perf_counter() - t0 < 30


# --------------------------------------------------- every example file with bottom track
BT_FILES = {  # file: dolfyn's reading of it (its first ensembles)
    "RDI_withBT.000": "RDI_withBT.nc",
    "vmdas02_os.ENR": "vmdas02_os.nc",
    "RiverPro_test01.PD0": "RiverPro_test01.nc",
    "winriver01.PD0": "winriver01.nc",
    "winriver02.PD0": "winriver02.nc",
    "winriver02_transect.PD0": "winriver02_transect.nc",
}


@pytest.mark.parametrize("name", sorted(BT_FILES))
def test_every_bottom_track_file_imports_with_dolfyns_speed(tmp_path, name):
    """Each of the six example files with bottom track imports (beam, earth and ship coordinates);
    with dolfyn's validity rule, on every ensemble of dolfyn's reading whose values are not the
    bad-value flag, the speed over ground |v_bt| equals dolfyn's to 1e-5 m/s (its beam data through
    its own beam-to-instrument matrix)."""
    out = tmp_path / "x.h5"
    assert auvsim(["import", "pd0", str(PD0 / name), "--out", str(out), "--beam-validity", "dolfyn", "-q"]) == 0
    with open_dataset(out) as ds:
        (tid,) = ds.trajectories()
        v = ds.load(tid, groups=("dvl",))["dvl"]["velocity_dvl_mps"]
    with h5py.File(PD0 / BT_FILES[name]) as h:
        g = h["vel_bt"][()].astype(float)  # [4, J], the file's coordinates
        coord = h.attrs["coord_sys"]
        coord = coord.decode() if isinstance(coord, bytes) else coord
        flagged = np.isclose(g, -32.768)
        if coord == "beam":
            ok = ~flagged.any(axis=0)
            g = h["beam2inst_orientmat"][()] @ g
        else:
            ok = ~flagged[:3].any(axis=0)
    J = g.shape[1]
    speed_dolfyn = np.linalg.norm(g[:3].T, axis=1)
    speed = np.linalg.norm(v[:J], axis=1)
    assert np.isfinite(speed[ok]).all()  # every ensemble dolfyn's values allow has a velocity here
    assert np.abs(speed[ok] - speed_dolfyn[ok]).max(initial=0) < 1e-5
    if name != "RDI_withBT.000":  # its first 100 ensembles have no bottom lock (test_frames_match_dolfyn)
        assert ok.sum() >= 50


def test_ship_coordinates_match_dolfyns_ship_to_earth_rotation():
    """winriver02 (ship coordinates, pitch and roll applied, EA 0): the instrument velocity rotated to
    earth equals dolfyn's own ship -> earth rotation of the file to float32 rounding."""
    r = read_pd0(PD0 / "winriver02.PD0")
    assert set(r.coord_sys) == {"ship"} and r.use_tilts.all() and (r.heading_alignment_deg == 0).all()
    v = bottom_velocity_instrument(r, beam_validity(r))
    with h5py.File(PD0 / "winriver02_rotate_ship2earth.nc") as h:
        g = h["vel_bt"][()].astype(float).T[:, :3]
    A = attitude_matrix(r.heading_deg, r.pitch_deg, r.roll_deg)[: len(g)]
    earth = np.einsum("jba,jb->ja", A, v[: len(g)])
    ok = np.isfinite(g).all(axis=1)
    assert ok.sum() == len(g) == 74
    assert np.abs(earth[ok] - g[ok]).max() < 1e-6


def test_the_validity_rule_is_an_option_and_what_it_drops_is_noted(tmp_path):
    """RiverPro_test01 reports percent good 0 on three beams: auvsim's rule finds no solution and says
    why, dolfyn's keeps every ensemble."""
    got = {}
    for rule in ("auvsim", "dolfyn"):
        out = tmp_path / f"{rule}.h5"
        args = ["import", "pd0", str(PD0 / "RiverPro_test01.PD0"), "--out", str(out), "--beam-validity", rule, "-q"]
        assert auvsim(args) == 0
        with open_dataset(out) as ds:
            g = ds.file["trajectories/RiverPro_test01"]
            got[rule] = (int(g["dvl/bottom_lock"][()].sum()), g.attrs["notes"])
    assert got["auvsim"][0] == 0 and "percent good 0 in 273" in got["auvsim"][1]
    assert got["dolfyn"][0] == 273 and "dolfyn keeps them" not in got["dolfyn"][1]


@pytest.mark.parametrize(
    "name, message",
    [
        ("vmdas01_wh.ENX", "no bottom-track data"),
        ("RDI_7f79.000", "no bottom-track data"),
        ("RDI_7f79_2.000", "no bottom-track data"),
        ("RDI_test01.000", "no bottom-track data"),
        ("sentinelv_b5.pd0", "beam angle code 3"),
    ],
)
def test_the_files_without_bottom_track_are_refused_by_name(tmp_path, capsys, name, message):
    out = tmp_path / "x.h5"
    assert auvsim(["import", "pd0", str(PD0 / name), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and name in err and "Traceback" not in err
    assert not out.exists()


def test_a_user_given_ping_interval_times_a_file_without_a_time_base(tmp_path, capsys):
    """Clock unusable and ping interval zero: refused, naming --ping-interval-s; with it, the
    ensembles are timed as ensemble number x the interval given."""
    t, _, beams, rng = _track()
    f = tmp_path / "noclock.000"
    f.write_bytes(pd0_bytes(t, beams, rng, bad_clock=list(range(len(t))), tpp_s=0.0))
    out = tmp_path / "x.h5"
    assert auvsim(["import", "pd0", str(f), "--out", str(out)]) == 2
    assert "--ping-interval-s" in capsys.readouterr().err and not out.exists()
    assert auvsim(["import", "pd0", str(f), "--out", str(out), "--ping-interval-s", "0.5", "-q"]) == 0
    with open_dataset(out) as ds:
        g = ds.file["trajectories/noclock"]
        assert g.attrs["time_source"] == "ping_interval"
        assert np.allclose(g["dvl/time_s"][()], 0.5 * np.arange(len(t)))
    assert auvsim(["import", "pd0", str(f), "--out", str(tmp_path / "y.h5"), "--ping-interval-s", "-1"]) == 2
    assert "must be a positive number" in capsys.readouterr().err


def test_the_importers_do_not_load_the_simulator(tmp_path):
    """Importing a PD0 file (and importing the importers) loads neither MuJoCo, numba, scipy nor torch."""
    import subprocess
    import sys

    code = (
        "import sys; from auvsim.cli import main; import auvsim.importers.csv, auvsim.importers.rosbag;"
        f"rc = main(['import', 'pd0', {str(PD0 / 'winriver02.PD0')!r}, '--out', {str(tmp_path / 'x.h5')!r}, '-q']);"
        "print(rc, sorted(k for k in ('mujoco', 'numba', 'scipy', 'torch') if k in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[-2] == "0 []", out.stdout


def test_a_recording_with_a_real_clock_has_cf_time_units(tmp_path):
    """The ensemble clock becomes CF time units (seconds since the first ensemble), which xarray
    decodes to the same instants as the clock."""
    xr = pytest.importorskip("xarray")
    from auvsim.data.reader import to_xarray

    out = tmp_path / "bt.h5"
    assert auvsim(["import", "pd0", str(PD0 / "RDI_withBT.000"), "--out", str(out), "-q"]) == 0
    with h5py.File(out) as f:
        assert f["trajectories/RDI_withBT/dvl/time_s"].attrs["units"].startswith("seconds since 2017-05-24T11:50:13.4")
    x = to_xarray(out, "RDI_withBT", "dvl")
    r = read_pd0(PD0 / "RDI_withBT.000")
    got = x["time_s"].values.astype("datetime64[ns]").astype(np.int64) / 1e9
    assert np.allclose(got, r.clock_unix_s, rtol=0, atol=1e-3) and xr
