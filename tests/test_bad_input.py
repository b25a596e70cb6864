"""Bad input and faults: every input is accepted and correct, or refused with a named error
(exit code 2 on the command line, no traceback), and nothing already written is lost.

Command-line cases run the real entry points in a subprocess; library cases call the
functions those entry points call. The property-based part (hypothesis) throws random
values at every configuration key."""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvsim import jsonio, tomlio
from auvsim.data.config import ConfigError, build_config, load_preset, validate_config
from auvsim.data.reader import DatasetError, open_dataset
from auvsim.estimation.interface import EstimatorError, call_predict, check_label
from auvsim.importers.csv import import_recording
from auvsim.importers.mapping import load_mapping
from auvsim.importers.recording import RecordingError
from auvsim.stress.run import safe_predict
from auvsim.vehicles.loader import MODELS_DIR

ROOT = Path(__file__).resolve().parent.parent
SNAPIR = ROOT.parent / "shared" / "data" / "snapir_akit"
GEN = [
    sys.executable,
    str(ROOT / "generate.py"),
    "--preset",
    "quick",
    "--trajectories",
    "2",
    "--duration",
    "4",
    "--quiet",
]


def cli(args, timeout=120, **kw):
    p = subprocess.run(args, capture_output=True, text=True, timeout=timeout, cwd=ROOT, **kw)
    return p.returncode, p.stdout, p.stderr


def refused(args, *needles, timeout=120):
    rc, out, err = cli(args, timeout)
    assert "Traceback" not in err, err
    assert rc == 2, (rc, err)
    for n in needles:
        assert n in err, (n, err)
    return err


def _vehicle_variant(tmp_path, pattern, repl, name="variant"):
    text = (MODELS_DIR / "snapir_a18d" / "snapir_a18d.xml").read_text()
    new, n = re.subn(pattern, repl, text, count=1, flags=re.S)
    assert n == 1
    p = tmp_path / f"{name}.xml"
    p.write_text(new)
    return p


# ------------------------------------------------------------------ generate.py
@pytest.mark.parametrize(
    "override,needle",
    [
        ("dvl.rate_hz=3", "dvl.rate_hz: 3 Hz must divide"),
        ('mission.maneuvers=[["turn"]]', "mission.maneuvers: expected a list of maneuver names"),
        ("depth.lever_arm_m=[nan,0,0]", "depth.lever_arm_m[0]: nan is not a finite number"),
        ('depth.lever_arm_m=[0,0,"nan"]', "depth.lever_arm_m: expected numbers"),
        ("dvl.noise_mps=inf", "dvl.noise_mps: inf is not a finite number"),
        ("dataset.trajectories=0", "dataset.trajectories"),
    ],
)
def test_generate_refuses_bad_settings_before_writing(tmp_path, override, needle):
    out = tmp_path / "d.h5"
    refused(GEN + ["--out", str(out), "--set", override], needle)
    assert list(tmp_path.iterdir()) == []  # neither the file nor a .partial


@pytest.mark.parametrize(
    "pattern,repl,needle",
    [
        (r'hydro_buoyancy" data="[^"]*"', 'hydro_buoyancy" data="nan"', "hydro_buoyancy is not finite"),
        (r'(hydro_added_mass" data="\s*)16\.21635417676133 ', r"\g<1>", "hydro_added_mass needs 36"),
        (r"</mujoco>", "", "malformed XML"),
        (r'hydro_prop_max_rpm" data="712"', 'hydro_prop_max_rpm" data="10000000"', "no level speed"),
        (r'<numeric name="autopilot_speed_kp".*name="autopilot_pitch_kd"[^>]*/>', "", "no autopilot gains"),
    ],
)
def test_generate_refuses_bad_vehicle_files_by_field(tmp_path, pattern, repl, needle):
    veh = _vehicle_variant(tmp_path, pattern, repl)
    out = tmp_path / "d.h5"
    refused(GEN + ["--out", str(out), "--vehicle", str(veh)], "dataset.vehicle", needle)
    assert not out.exists() and not out.with_name("d.h5.partial").exists()


def test_a_copy_of_a_shipped_vehicle_elsewhere_works_like_it(tmp_path):
    """--vehicle PATH: the file's own gains and parameters, whatever its name and folder."""
    (tmp_path / "elsewhere").mkdir()
    veh = tmp_path / "elsewhere" / "my_auv.xml"
    veh.write_text((MODELS_DIR / "snapir_a18d" / "snapir_a18d.xml").read_text())
    rc, _, err = cli(GEN + ["--out", str(tmp_path / "d.h5"), "--vehicle", str(veh)])
    assert rc == 0, err
    with h5py.File(tmp_path / "d.h5") as f:
        assert f["trajectories/000000"].attrs["vehicle"] == str(veh)


def test_generate_refuses_bad_output_paths(tmp_path):
    (tmp_path / "file").write_text("x")
    refused(GEN + ["--out", str(tmp_path / "file" / "d.h5")], "is a file, not a directory")
    (tmp_path / "dir.h5").mkdir()
    refused(GEN + ["--out", str(tmp_path / "dir.h5"), "--overwrite"], "is a directory")
    ro = tmp_path / "readonly"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("running as a user who can write anywhere")
        refused(GEN + ["--out", str(ro / "d.h5")], "not writable")
    finally:
        ro.chmod(0o700)


def test_generate_refuses_a_plan_larger_than_the_disk(tmp_path):
    err = refused(
        GEN[:4] + ["--trajectories", "1000000", "--duration", "36000", "--quiet", "--out", str(tmp_path / "d.h5")],
        "dataset.trajectories",
        "GB free",
    )
    assert not (tmp_path / "d.h5.partial").exists(), err


def test_generate_scheduler_that_is_not_there(tmp_path):
    refused(GEN + ["--out", str(tmp_path / "d.h5"), "--scheduler", "tcp://127.0.0.1:9"], "--scheduler", timeout=60)
    assert list(tmp_path.iterdir()) == []


def test_damaged_partial_is_refused_on_resume(tmp_path):
    out = tmp_path / "d.h5"
    partial = tmp_path / "d.h5.partial"
    rc, _, err = cli(GEN + ["--out", str(out)])
    assert rc == 0, err
    shutil.copy(out, partial)
    out.unlink()
    with open(partial, "r+b") as f:
        f.truncate(partial.stat().st_size // 2)
    refused(GEN + ["--out", str(out), "--resume"], str(partial))
    assert partial.exists()  # left for the user to inspect or delete, never silently replaced


def test_divergence_names_the_trajectory(tmp_path, monkeypatch):
    from auvsim.data import generate as datagen
    from auvsim.dynamics.world import World

    monkeypatch.setattr(World, "max_speed_mps", 0.5)  # every vehicle "diverges" when it speeds up
    cfg = load_preset("quick")
    cfg["dataset"].update(trajectories=3, duration_s=20.0, batch_size=2)
    with pytest.raises(ConfigError, match=r"trajectory 00000[0-2] \(seed \d+\) diverged at t = .*kept in .*partial"):
        datagen.generate(cfg, tmp_path / "d.h5", progress=False)


@pytest.mark.parametrize(
    "workers, sig, code, said",
    [
        (1, signal.SIGINT, 130, "interrupted"),
        (2, signal.SIGINT, 130, "interrupted"),
        (1, signal.SIGTERM, 143, "terminated (SIGTERM)"),
    ],
)
def test_ctrl_c_leaves_a_resumable_file(tmp_path, workers, sig, code, said):
    """Ctrl-C or SIGTERM of the parent (one worker with its batch writer, or two workers writing into
    the file themselves: the batches being written are finished, the rest cancelled)."""
    out = tmp_path / "d.h5"
    args = GEN[:4] + [  # far more work than the first trajectory: interrupted long before the end
        "--trajectories",
        "12",
        "--duration",
        "120",
        "--quiet",
        "--out",
        str(out),
        "--set",
        "dataset.batch_size=1",
        "--workers",
        str(workers),
    ]
    # SIGINT at its default in the child, so that Python turns it into KeyboardInterrupt even when the suite
    # itself was started in the background (where the shell hands SIGINT down ignored)
    p = subprocess.Popen(
        args,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    partial = tmp_path / "d.h5.partial"
    t0 = time.time()
    while time.time() - t0 < 60:  # wait until the first trajectory is in the file
        assert p.poll() is None, "generation ended before it could be interrupted"
        if partial.exists():
            try:
                with h5py.File(partial, "r", locking=False) as f:
                    if len(f["trajectories"]) >= 1:
                        break
            except (OSError, KeyError):
                pass
        time.sleep(0.2)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert "Traceback" not in err, err
    assert p.returncode == code and said in err and "--resume" in err, err
    assert partial.exists() and not out.exists()
    rc, _, err = cli(args + ["--resume"])
    assert rc == 0, err
    with open_dataset(out) as ds:
        assert len(ds.trajectories()) == 12


@pytest.mark.parametrize("workers, method", [(2, "fork"), (2, "spawn")])
def test_workers_exit_when_the_parent_is_killed(tmp_path, workers, method):
    """Two workers, forked or spawned (a forked batch writer is not among them: it writes its one
    batch to the end and exits, so that the file keeps it whole)."""
    args = GEN[:4] + [
        "--trajectories",
        "4",
        "--duration",
        "600",
        "--quiet",
        "--out",
        str(tmp_path / "d.h5"),
        "--workers",
        str(workers),
        "--set",
        "dataset.batch_size=1",
    ]
    env = dict(os.environ, AUVSIM_START_METHOD=method)
    p = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)

    def children():
        out = subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True, text=True).stdout.split()
        return [int(x) for x in out]

    t0 = time.time()
    kids = []
    while time.time() - t0 < 60 and len(kids) < workers:
        kids = [  # forked ones run the parent's command line, spawned ones multiprocessing's
            k
            for k in children()
            if Path(f"/proc/{k}/cmdline").exists()
            and b"resource_tracker" not in Path(f"/proc/{k}/cmdline").read_bytes()
        ]
        time.sleep(0.2)
    assert kids, "no worker processes started"
    time.sleep(1.0)
    p.kill()
    p.wait()
    t1 = time.time()
    while time.time() - t1 < 15 and any(
        Path(f"/proc/{k}").exists() and "Z" not in Path(f"/proc/{k}/stat").read_text().split()[2] for k in kids
    ):
        time.sleep(0.2)
    alive = [
        k for k in kids if Path(f"/proc/{k}").exists() and "Z" not in Path(f"/proc/{k}/stat").read_text().split()[2]
    ]
    for k in alive:
        os.kill(k, signal.SIGKILL)
    assert not alive, f"workers {alive} outlived their parent by 15 s"


# ------------------------------------------------------------------ datasets
def test_random_bytes_in_a_dataset_are_refused_by_name(tmp_path):
    src = tmp_path / "ok.h5"
    rc, _, err = cli(GEN + ["--out", str(src)])
    assert rc == 0, err
    size = src.stat().st_size
    rng = np.random.default_rng(0)
    for trial in range(20):
        dst = tmp_path / "bad.h5"
        shutil.copy(src, dst)
        with open(dst, "r+b") as f:
            f.seek(int(rng.integers(0, size - 600)))
            f.write(rng.bytes(512))
        try:
            with open_dataset(dst) as ds:
                for tid in ds.trajectories():
                    ds.load(tid)
                    ds.attrs(tid)
        except DatasetError as exc:
            assert str(dst) in str(exc)


# ------------------------------------------------------------------ sea data
def _trajectory1(tmp_path):
    d = tmp_path / "Trajectory1"
    d.mkdir(exist_ok=True)
    for name in ("DVL_trajectory1.csv", "GT_trajectory1.csv"):
        shutil.copy(SNAPIR / "Trajectory1" / name, d / name)
    return d


def _rewrite(path, fn):
    lines = path.read_text().splitlines()
    header = [h.strip() for h in lines[0].split(",")]
    rows = [np.array(r.split(","), float) for r in lines[1:]]
    rows = fn(header, np.array(rows))
    if rows is None:
        path.write_text(lines[0] + "\n")
    else:
        path.write_text(lines[0] + "\n" + "\n".join(",".join(repr(float(x)) for x in r) for r in rows) + "\n")


@pytest.mark.skipif(not SNAPIR.exists(), reason="Snapir sea data not beside the repository")
@pytest.mark.parametrize(
    "which,fn,needle",
    [
        ("GT", lambda h, r: None, "a header but no data rows"),
        ("DVL", lambda h, r: r[:1], "1 data row(s)"),
        (
            "GT",
            lambda h, r: np.where(
                np.isin(np.arange(r.shape[1]), [h.index("Roll [rad]"), h.index("Pitch [rad]"), h.index("Yaw [rad]")]),
                np.rad2deg(r),
                r,
            ),
            "exceeds 90 degrees",
        ),
        (
            "DVL",
            lambda h, r: np.where(np.arange(r.shape[1]) == h.index("Time [s]"), r * 1000, r),
            "time in milliseconds",
        ),
        (
            "DVL",
            lambda h, r: np.where(
                np.isin(np.arange(r.shape[1]), [h.index(c) for c in ("DVL X [m/s]", "DVL Y [m/s]", "DVL Z [m/s]")]),
                r * 1000,
                r,
            ),
            "are the DVL velocities in m/s",
        ),
    ],
)
def test_sea_csv_in_wrong_units_or_too_short_is_refused(tmp_path, which, fn, needle):
    d = _trajectory1(tmp_path)
    _rewrite(d / f"{which}_trajectory1.csv", fn)
    with pytest.raises(RecordingError, match=re.escape(needle)):
        import_recording(
            {"dvl": d / "DVL_trajectory1.csv", "truth": d / "GT_trajectory1.csv"}, load_mapping("snapir_akit")
        )


@pytest.mark.skipif(not SNAPIR.exists(), reason="Snapir sea data not beside the repository")
def test_seadata_command_line(tmp_path):
    out = tmp_path / "s.h5"
    seadata = [sys.executable, "-m", "auvsim.importers.snapir", "--root", str(SNAPIR), "--out", str(out)]
    refused(seadata + ["--train", "1-x"], "'1-x' is not a trajectory number")
    refused(seadata + ["--train", "", "--test", ""], "select no trajectories")
    assert not out.exists()
    rc, _, err = cli(seadata + ["--train", "1", "--test", "2"])
    assert rc == 0, err
    before = out.read_bytes()
    refused(seadata + ["--train", "3", "--test", "4"], "exists; pass --overwrite")
    assert out.read_bytes() == before  # the existing file is untouched


# ------------------------------------------------------------------ training and estimators
def test_train_refuses_meaningless_numbers(tmp_path):
    for opt, needle in (
        (["--epochs", "0"], "--epochs must be >= 1"),
        (["--batch", "0"], "--batch must be >= 1"),
        (["--lr", "-1"], "--lr must be in (0, 1)"),
        (["--trajectories", "999999"], "no trajectory '999999'"),
    ):
        refused(
            [
                sys.executable,
                "-m",
                "train",
                "pretrain",
                "--data",
                str(tmp_path / "none.h5"),
                "--out",
                str(tmp_path / "r"),
                *opt,
            ]
            if opt[0] != "--trajectories"
            else [
                sys.executable,
                "-m",
                "train",
                "pretrain",
                "--data",
                str(_small_dataset(tmp_path)),
                "--out",
                str(tmp_path / "r"),
                "--epochs",
                "1",
                *opt,
            ],
            needle,
        )


def _small_dataset(tmp_path):
    p = tmp_path / "small.h5"
    if not p.exists():
        rc, _, err = cli(
            GEN[:4]
            + [
                "--trajectories",
                "4",
                "--duration",
                "40",
                "--quiet",
                "--out",
                str(p),
                "--set",
                "dataset.split={train = 0.5, val = 0.0, test = 0.5}",
            ]
        )
        assert rc == 0, err
    return p


class _Est:
    window = 3
    name = "bad"

    def __init__(self, kind):
        self.kind = kind

    def predict(self, X, t, valid):
        m = len(X)
        if self.kind == "raises":
            raise RuntimeError("sensor model exploded")
        if self.kind == "shape":
            return np.zeros((m, 2)), np.ones(m, bool)
        if self.kind == "scalar":
            return np.zeros((m, 3)), True
        if self.kind == "inf":
            a = np.zeros((m, 3))
            a[0] = np.inf
            return a, np.ones(m, bool)
        if self.kind == "sleeps":
            time.sleep(30)
        return np.zeros((m, 3)), np.ones(m, bool)


@pytest.mark.parametrize(
    "kind,needle",
    [
        ("raises", "raised RuntimeError: sensor model exploded"),
        ("shape", "of shape (5, 2), expected (5, 3)"),
        ("scalar", "availability of shape ()"),
        ("sleeps", "did not return within 0.5 s"),
    ],
)
def test_estimator_faults_are_named(kind, needle):
    X, t, v = np.zeros((5, 3, 3)), np.zeros((5, 3)), np.ones((5, 3), bool)
    with pytest.raises(EstimatorError, match=re.escape("estimator mine: ") + ".*" + re.escape(needle)):
        call_predict(_Est(kind), "mine", X, t, v, timeout_s=0.5)
    a, ok, counts = safe_predict(_Est(kind), X, t, v, "mine") if kind != "sleeps" else (None, None, None)
    if counts is not None:  # the stress harness counts it as a crash and keeps why
        assert counts["crashes"] == 1 and needle in counts["crash_reason"] and not ok.any()


def test_evaluate_refuses_inf_and_a_checkpoint_of_another_label(tmp_path):
    from auvsim.training.evaluate import evaluate

    with open_dataset(_small_dataset(tmp_path)) as ds:
        with pytest.raises(EstimatorError, match="returned NaN or infinity for 1 of"):
            evaluate(ds, [_Est("inf")], "test", "vdot_b", ls_train_trajectories=ds.trajectories())
    est = _Est("ok")
    est.checkpoint = {"label": "a_inertial_b"}
    with pytest.raises(EstimatorError, match="trained on label 'a_inertial_b', scored against 'vdot_b'"):
        check_label(est, "model.pt", "vdot_b")
    check_label(est, "model.pt", "a_inertial_b")


def test_stress_counts_inf_as_silent_not_as_a_number():
    X, t, v = np.zeros((5, 3, 3)), np.zeros((5, 3)), np.ones((5, 3), bool)
    a, ok, counts = safe_predict(_Est("inf"), X, t, v, "mine")
    assert counts["silent_nan"] == 1 and ok.sum() == 4 and counts["crashes"] == 0


# ------------------------------------------------------------------ strict JSON
def _strict_loads(text):
    """json.loads that fails on the non-standard constants NaN, Infinity, -Infinity."""

    def refuse(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


finite_or_not = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(), st.text(max_size=5), st.booleans(), st.none()
)
nested = st.recursive(
    finite_or_not,
    lambda c: st.one_of(st.lists(c, max_size=4), st.dictionaries(st.text(max_size=4), c, max_size=4)),
    max_leaves=20,
)


@given(nested)
def test_result_json_is_strict(obj):
    text = jsonio.dumps(obj)
    back = _strict_loads(text)

    def same(a, b):
        if isinstance(a, float) and not math.isfinite(a):
            return b is None
        if isinstance(a, dict):
            return all(same(v, b[k]) for k, v in a.items())
        if isinstance(a, list):
            return all(same(x, y) for x, y in zip(a, b))
        return a == b

    assert same(obj, back)


# ------------------------------------------------------------------ configuration, property-based
BASE = load_preset("quick")
KEYS = [(s, k) for s, sec in validate_config(BASE).items() if isinstance(sec, dict) for k in sec]
values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**12), 10**12),
    st.booleans(),
    st.text(max_size=8),
    st.lists(st.floats(-1e3, 1e3), max_size=4),
    st.lists(st.lists(st.integers(-5, 5), max_size=3), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(KEYS), values), min_size=1, max_size=3))
def test_any_configuration_value_is_accepted_or_refused_by_name(changes):
    cfg = json.loads(json.dumps(BASE))
    for (section, key), v in changes:
        cfg.setdefault(section, {})[key] = v
    try:
        out = validate_config(cfg)
    except ConfigError as exc:
        assert any(f"{s}" in str(exc) for (s, _), _ in changes) or "seabed" in str(exc) or "mission" in str(exc), exc
        return
    # accepted: the normalised configuration holds only finite numbers
    _strict_loads(json.dumps(out))


def test_seabed_traps_are_warned_about(tmp_path):
    """Data that would be written without a word before: a seabed beyond the DVL range, a slope
    that the mission passes through, vehicles that can leave the seabed grid."""
    from auvsim.data.config import seabed_warnings

    base = load_preset("quick")
    assert seabed_warnings(build_config(base)) == []
    deep = json.loads(json.dumps(base))
    deep["seabed"] = {"kind": "flat", "depth_m": 400.0, "size_m": 3000.0}
    assert any("dvl.max_range_m" in w for w in seabed_warnings(build_config(deep)))
    slope = json.loads(json.dumps(base))
    slope["seabed"] = {"kind": "sloped", "depth_m": 60.0, "slope_deg": 20.0, "size_m": 3000.0}
    assert any("seabed.slope_deg" in w for w in seabed_warnings(build_config(slope)))
    small = json.loads(json.dumps(base))
    small["seabed"] = {"kind": "flat", "depth_m": 60.0, "size_m": 100.0, "resolution_m": 5.0}
    assert any("seabed.size_m" in w for w in seabed_warnings(build_config(small)))
    rc, _, err = cli(GEN + ["--out", str(tmp_path / "d.h5"), "--set", "seabed.depth_m=400"])
    assert rc == 0 and "warning: seabed.depth_m" in err, err


def test_the_estimator_timeout_is_an_option_scaled_by_the_windows(tmp_path, capsys):
    from auvsim.estimation.interface import PREDICT_TIMEOUT_S, predict_limit_s
    from auvsim.training.cli import main as train_main
    from tests.helpers_recording import write_recording

    assert PREDICT_TIMEOUT_S == 120.0  # the documented default, per 10,000 windows
    assert predict_limit_s(500, 120.0) == 120.0 and predict_limit_s(50_000, 120.0) == 600.0
    write_recording(tmp_path / "r.h5", {"r01": 0.0, "r02": 0.0}, {"r01": "train", "r02": "test"}, n=80)
    t0 = time.time()
    argv = ["evaluate", "--model", "tests.helpers_estimator:Hangs", "--data", str(tmp_path / "r.h5")]
    assert train_main([*argv, "--estimator-timeout", "0.5"]) == 2
    assert time.time() - t0 < 20
    err = capsys.readouterr().err
    assert "estimator hangs: predict() did not return within 0.5 s" in err and "--estimator-timeout" in err
    assert train_main([*argv, "--estimator-timeout", "0"]) == 2
    assert "--estimator-timeout must be > 0" in capsys.readouterr().err


@pytest.mark.skipif(not SNAPIR.exists(), reason="Snapir sea data not beside the repository")
def test_a_time_unit_off_by_1000_or_yaw_in_degrees_is_named_and_force_imports_it(tmp_path, caplog):
    """The mapping declares ms while the data are in s: every interval is 1 ms, inside the plausible
    range, but the velocities then change at thousands of times an AUV's acceleration. Yaw in degrees
    declared as rad: a yaw rate of hundreds of deg/s. --force imports with the warnings."""
    d = _trajectory1(tmp_path)
    files = {"dvl": d / "DVL_trajectory1.csv", "truth": d / "GT_trajectory1.csv"}
    text = (ROOT / "auvsim/importers/mappings/snapir_akit.toml").read_text()
    ms = tmp_path / "ms.toml"
    ms.write_text(text.replace('time = ["Time [s]", "s"]', 'time = ["Time [s]", "ms"]'))
    with pytest.raises(RecordingError, match=r"imply accelerations of .* m/s² .*is the time in the unit declared"):
        import_recording(files, load_mapping(str(ms)))
    with caplog.at_level("WARNING"):
        tr = import_recording(files, load_mapping(str(ms)), force=True)
    assert "imported anyway: --force" in caplog.text and len(tr["dvl"]["time_s"]) == 400
    _rewrite(files["truth"], lambda h, r: np.where(np.arange(r.shape[1]) == h.index("Yaw [rad]"), np.rad2deg(r), r))
    with pytest.raises(RecordingError, match=r"truth yaw: rates of .* deg/s"):
        import_recording(files, load_mapping("snapir_akit"))


def test_plans_that_do_not_fit_the_memory_are_refused_up_front(tmp_path, monkeypatch):
    """generate, stress and training estimate their peak memory before anything runs and refuse with
    both numbers and the option to change (the machine's memory is pretended to be 200 MB)."""
    from auvsim import memory
    from auvsim.data import generate as datagen
    from auvsim.stress.grid import load_grid
    from auvsim.stress.run import run_grid
    from auvsim.training.data import train_val
    from tests.helpers_recording import write_recording

    write_recording(tmp_path / "r.h5", {"r01": 0.0}, n=400)  # before the memory is made small
    monkeypatch.setattr(memory, "available_bytes", lambda: 200_000_000)
    cfg = load_preset("quick")
    cfg["dataset"].update(trajectories=64, duration_s=400.0, batch_size=64)
    with pytest.raises(ConfigError, match=r"dataset.batch_size: .* needs about .* GB of memory, but 0.2 GB"):
        datagen.generate(cfg, tmp_path / "big.h5", progress=False)
    assert not list(tmp_path.glob("big.h5*"))  # nothing written
    cfg["dataset"].update(batch_size=1, trajectories=2, duration_s=20.0)
    datagen.generate(cfg, tmp_path / "small.h5", progress=False)  # a plan that fits still runs
    grid = load_grid(None)
    grid["vehicles_per_scenario"], grid["duration_s"] = 5000, 3600.0
    with pytest.raises(memory.MemoryPlanError, match="lower vehicles_per_scenario"):
        run_grid(grid, ["zero"], tmp_path / "stress")
    monkeypatch.setattr(memory, "available_bytes", lambda: 100_000)
    with open_dataset(tmp_path / "r.h5") as ds, pytest.raises(memory.MemoryPlanError, match="training on 400 windows"):
        train_val(ds, 10, "vdot_b")


# ------------------------------------------------------------------ grids and missions, property-based
def _grid_cases():
    from auvsim.stress.grid import KINDS, GridError, raw_grid, validate_grid
    from auvsim.stress.navigation import KINDS as NAV_KINDS
    from auvsim.stress.navigation import NavGridError, check_grid

    return {
        "stress grid": (raw_grid("default"), KINDS, validate_grid, GridError),
        "navigation grid": (raw_grid("navigation"), NAV_KINDS, check_grid, NavGridError),
    }


GRID_CASES = _grid_cases()
GRID_KEYS = [(kind, key) for kind, (_, kinds, _, _) in GRID_CASES.items() for key in kinds]
any_value = st.one_of(
    values, st.just([]), st.just("false"), st.just("1.5"), st.lists(st.text(max_size=3), min_size=1, max_size=2)
)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(GRID_KEYS), any_value)
def test_any_grid_value_is_accepted_with_its_kind_or_refused_by_name(case, value):
    """A wrong type, shape or an empty list for any key of a stress or navigation grid: a GridError
    naming the key, never another exception; an accepted value has the key's declared kind (a
    boolean written as a string is refused, not read as true)."""
    from auvsim.checks import _is

    kind, key = case
    base, kinds, validate, error = GRID_CASES[kind]
    grid = json.loads(json.dumps(base))
    grid[key] = value
    try:
        validate(grid)
    except error as exc:
        assert f"grid.{key}" in str(exc) or "grid:" in str(exc) or "grid." in str(exc), exc
        return
    assert _is(kinds[key], value), (key, value)


MISSION = {
    "name": "m",
    "start": {"speed_mps": 1.5, "depth_m": 10.0, "heading_deg": 0.0},
    "segments": [{"type": "straight", "duration_s": 60.0, "speed_mps": 1.5}],
}
MISSION_PATHS = [("name",), ("start",), ("segments",), ("start", "speed_mps"), ("start", "depth_m")]
MISSION_PATHS += [("segments", 0, k) for k in MISSION["segments"][0]]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(MISSION_PATHS), any_value)
def test_any_mission_value_is_accepted_or_refused_by_name(path, value):
    from auvsim.guidance.maneuvers import MissionError, validate_mission

    m = json.loads(json.dumps(MISSION))
    d = m
    for p in path[:-1]:
        d = d[p]
    d[path[-1]] = value
    try:
        out = validate_mission(m)
    except MissionError as exc:
        assert str(path[-1]) in str(exc) or "segments" in str(exc) or "mission" in str(exc), exc
        return
    _strict_loads(json.dumps(out))  # accepted: finite numbers only


def _toml(v) -> str:
    """A TOML value (inline) for the mapping property test."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):  # a basic string: quotes, backslashes and control characters escaped
        return (
            '"' + "".join(f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F or c in '"\\' else c for c in v) + '"'
        )
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return "{" + ", ".join(f"{_toml(k)} = {_toml(x)}" for k, x in v.items()) + "}"


MAPPING = tomlio.loads((ROOT / "auvsim/importers/mappings/snapir_akit.toml").read_text())
MAPPING_KEYS = [("", k) for k in ("vehicle", "recordings", "mounting_rpy_deg", "encoding", "delimiter")]
MAPPING_KEYS += [(s, k) for s in ("dvl", "truth") for k in MAPPING[s]]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(MAPPING_KEYS), any_value.filter(lambda v: not (isinstance(v, dict) and not v)))
def test_any_mapping_value_is_accepted_or_refused_by_name(tmp_path_factory, key, value):
    """A CSV mapping with a wrong type or shape at any key: a MappingError naming the key, never another exception."""
    from auvsim.importers.mapping import MappingError, load_mapping

    m = json.loads(json.dumps(MAPPING))
    (m[key[0]] if key[0] else m)[key[1]] = value
    top = [f"{k} = {_toml(v)}" for k, v in m.items() if not isinstance(v, dict) or not key[0] and k == key[1]]
    tables = [f"[{s}]\n" + "\n".join(f"{k} = {_toml(v)}" for k, v in m[s].items()) for s in ("dvl", "truth")]
    p = tmp_path_factory.mktemp("map") / "m.toml"
    p.write_text("\n".join(top) + "\n\n" + "\n\n".join(tables) + "\n")
    try:
        out = load_mapping(p)
    except MappingError as exc:
        assert key[1] in str(exc) or (key[0] and key[0] in str(exc)), exc
        return
    # accepted: every value the importer reads has the type it needs
    assert out["recordings"] is None or isinstance(out["recordings"], str)
    assert isinstance(out["encoding"], str) and isinstance(out["delimiter"], str) and isinstance(out["vehicle"], str)
    for s in ("dvl", "truth"):
        assert out[s]["file"] is None or isinstance(out[s]["file"], str)
        assert all(isinstance(f["column"], str) and isinstance(f["scale"], float) for f in out[s]["fields"].values())


def _vehicle_numerics():
    from auvsim.vehicles.loader import resolve_vehicle_path as resolve

    text = resolve("remus100_fossen").read_text()
    return text, re.findall(r'<numeric name="([^"]+)"', text)


VEHICLE_TEXT, VEHICLE_NUMERICS = _vehicle_numerics()


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from(VEHICLE_NUMERICS),
    st.one_of(
        st.sampled_from(["abc", "", "nan", "inf", "1e400", "-1", "0", "1 2", " ".join(["1"] * 37)]),
        st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), max_size=8).map(
            lambda xs: " ".join(map(repr, xs))
        ),
    ),
)
def test_any_vehicle_numeric_is_accepted_or_refused_by_name(tmp_path_factory, name, data):
    """A vehicle file with any numeric field's data replaced (text, blank, NaN, overflow, negative, wrong
    length): a VehicleConfigError naming the field, or a vehicle whose numbers are all finite."""
    from auvsim.vehicles.loader import VehicleConfigError, load_vehicle

    text = re.sub(
        rf'(<numeric name="{re.escape(name)}" data=")[^"]*(")',
        lambda m: m.group(1) + data + m.group(2),
        VEHICLE_TEXT,
        count=1,
        flags=re.S,
    )
    p = tmp_path_factory.mktemp("veh") / "v.xml"
    p.write_text(text)
    try:
        v = load_vehicle(p)
    except VehicleConfigError as exc:
        assert name in str(exc) or "v.xml" in str(exc), exc
        return
    for k, val in v.hydro.items():
        if not isinstance(val, str):
            assert np.isfinite(np.asarray(val, float)).all(), (k, val)
