"""Navigation stress grid: DVL outages bridged in an INS/DVL EKF, scored in position error.

    auvsim stress --grid navigation --out DIR [--estimator SPEC ...] [--workers 2]

For each maneuver and IMU grade of the grid (`imus`: navigation_fog, tactical,
consumer_mems; auvsim.sensors.imu cites the figures), `vehicles` trajectories are generated
(the grid's preset with that maneuver and IMU only; an entry "a+b+c" flies random missions
mixing those maneuvers, segment after segment, and "mixed" every maneuver of a default random
mission, speed changes, dives and climbs included). On each, the EKF (auvsim.navigation.filter,
tuned to the dataset's sensors) runs through a DVL outage of each length starting at
`outage_start_s`, once per navigation mode and estimator:
  ins_only       no DVL inside the outage (estimator "none")
  bridge         the body velocity's change since the outage start, integrated from the
                 estimator's acceleration, as a pseudo-measurement against a clone of the
                 filter's state there (`bridge_clone = false`: the filter's velocity at the
                 start plus that change, as an absolute velocity)
  accel_update   the estimated acceleration as a filter measurement (in the outage with the
                 estimator's rollout σ_a(τ), counted as correlated)
and, with `normal_operation`, over the first `outage_start_s` seconds without an outage, the
filter started `initial_velocity_error_mps` off the truth (split equally over the three axes),
`initial_attitude_error_deg` off in heading and `initial_tilt_error_deg` (default 0) about the
north and the east axis each, a tilt (initial_errors):
  dvl_aided      INS/DVL/depth (estimator "none")
  accel_update   plus the estimator's vdot_b from the last DVL velocities at every ping
Pseudo-measurements pass the filter's consistency gate unless `innovation_gate = false`; the
bridged velocities of an outage count as correlated (NavConfig.bridge_correlated) unless
`bridge_correlated = false`.
Every run has a heading reference (navigation.aiding: the true yaw with white noise of
`heading_sigma_deg`, a table by IMU grade, default aiding.HEADING_SIGMA_DEG, at
`heading_rate_hz`, 1 Hz) unless `heading_aid = false`; it keeps working in an outage.
Estimators: zero, ls4 (least squares over 4 pings), truth (the true vdot_b at the
pings: the upper bound of bridging) and any --estimator (auvsim.estimation.interface specs),
each with its timing and σ for the filter, from a calibration set of the grid's vehicle and
maneuvers drawn with another seed, `calibration_vehicles` per maneuver (default `vehicles`; the
navigation grid's 8) (calibrate_sigmas; `calibrate_sigma = false`: NavConfig's σ,
no timing): its vdot_b RMSE against the truth at the ping, the σ of its accel update in an
outage; the lag behind its newest DVL sample at which its vdot_b best matches the truth
(navigation.timing; least squares over 4 pings: about 1.5 s, its window's centre) and its RMSE
there, with which the accel update in normal operation applies it at that time
(`align_estimates = false`: at the ping, with the RMSE there); and its rollout error σ(τ)
(navigation.rollout: the estimator fed its own output, as in the bridge) as its bridge σ
(`rollout_sigma = false`: a σ growing by the RMSE per second instead), in `rollout_bins` bins
(default 3; 1: pooled) by the velocity spread of the last `rollout_regime_pings` measured pings
before the outage (navigation.rollout; the navigation grid's 30; 0 or unset: by the dynamic
amplitude of the last window), with `calibration_per_maneuver = true` (the navigation grid's) on
a calibration set flying each maneuver alone, as the scenarios do (false or unset: the rollouts on
the random missions of the first set). Where the zero predictor's rollout σ is the smaller at a
time in the outage, the bridge applies the velocity held from the outage start with that σ instead
(`bridge_fallback = false`: never; records count it as bridge_held);
`accel_sigma_mps2` (a table by estimator name) overrides the accel update's; truth 0.003 m/s².
`dvl_sigma_scale` (default 1) states the filter's DVL beam σ as that multiple of the sensor's, in
every mode: a conservatively tuned INS/DVL baseline. `dvl_noise_mps` sets the DVL's horizontal
noise (auvsim.sensors.dvl.DVLConfig; the preset's 0.02 m/s unless set), the filter tuned to it.
Records in DIR/results.json: scenario, imu_grade, heading_sigma_deg (None: no heading aid),
estimator, estimator_sigma_mps2, estimator_lag_s, nav_mode, outage_s (0: normal operation), pos_error_end_m
(horizontal, at the end of the outage or run), pos_error_pct_dt (the same in % of the
horizontal distance travelled in the outage or run), vel_rmse_mps (over the outage or run), pos_rmse_m, vertical_error_end_m,
vel_error_end_mps, pos_error_start_m, nees_end (position-velocity NEES at the end, 6 degrees
of freedom), rejected (pseudo-measurements refused by the gate), bridge_held (bridge updates that
applied the held velocity), bridge_z2 (bridge runs: the mean squared error of its bridged
velocities over their stated σ², per axis; about 1 where the σ is right: navigation.scoring),
convergence_s (normal
operation: when the velocity error last rose above 0.05 m/s), growth_m (horizontal error each
second). Figure DIR/position_error.png: horizontal error against time in outage per mode and
estimator (mean over scenarios), one panel per length.
"""

from __future__ import annotations

import contextlib
import dataclasses
import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np

from auvsim import console, jsonio
from auvsim.checks import check_kinds
from auvsim.estimation.interface import accepts_context, check_label, load_estimator
from auvsim.estimation.least_squares import LeastSquares, ZeroPredictor
from auvsim.guidance.maneuvers import random_kinds
from auvsim.navigation.aiding import HEADING_SIGMA_DEG, heading_reference
from auvsim.navigation.filter import CHI2_3DOF_999 as CHI2
from auvsim.navigation.filter import MODES, run_filter
from auvsim.navigation.scoring import bridge_z2, score_run
from auvsim.navigation.timing import calibrate_lag, truth_at
from auvsim.navigation.tuning import nav_config

GRID_KEYS = {
    "kind",
    "name",
    "seed",
    "preset",
    "vehicles",
    "duration_s",
    "maneuvers",
    "outages_s",
    "outage_start_s",
    "modes",
    "estimators",
    "window",
    "imu",
    "imus",
    "normal_operation",
    "initial_velocity_error_mps",
    "initial_attitude_error_deg",
    "initial_tilt_error_deg",
    "innovation_gate",
    "accel_sigma_mps2",
    "heading_aid",
    "heading_sigma_deg",
    "heading_rate_hz",
    "bridge_correlated",
    "bridge_clone",
    "calibrate_sigma",
    "rollout_sigma",
    "rollout_bins",
    "rollout_regime_pings",
    "calibration_per_maneuver",
    "calibration_vehicles",
    "bridge_fallback",
    "align_estimates",
    "dvl_sigma_scale",
    "dvl_noise_mps",
}


class NavGridError(ValueError):
    """A navigation grid that cannot run; the message names the key."""


#: the kind of each key (auvsim.checks)
KINDS = {
    "kind": "str",
    "name": "str",
    "seed": "int",
    "preset": "str",
    "vehicles": "int",
    "duration_s": "number",
    "maneuvers": "strs",
    "outages_s": "numbers",
    "outage_start_s": "number",
    "modes": "strs",
    "estimators": "strs",
    "window": "int",
    "imu": "str",
    "imus": "strs",
    "normal_operation": "bool",
    "initial_velocity_error_mps": "number",
    "initial_attitude_error_deg": "number",
    "initial_tilt_error_deg": "number",
    "innovation_gate": "bool",
    "accel_sigma_mps2": "table",
    "heading_aid": "bool",
    "heading_sigma_deg": "table",
    "heading_rate_hz": "number",
    "bridge_correlated": "bool",
    "bridge_clone": "bool",
    "calibrate_sigma": "bool",
    "rollout_sigma": "bool",
    "rollout_bins": "int",
    "rollout_regime_pings": "int",
    "calibration_per_maneuver": "bool",
    "calibration_vehicles": "int",
    "bridge_fallback": "bool",
    "align_estimates": "bool",
    "dvl_sigma_scale": "number",
    "dvl_noise_mps": "number",
}
#: a normal-operation run has converged once its velocity error stays below this [m/s]
CONVERGED_MPS = 0.05


def check_grid(grid: dict) -> dict:
    """A navigation grid checked key by key (NavGridError naming the key)."""
    check_kinds(grid, KINDS, "grid", NavGridError)
    missing = sorted({"duration_s", "outage_start_s", "outages_s"} - set(grid))
    if missing:
        raise NavGridError(f"grid: missing key(s) {missing}")
    for key in ("vehicles", "calibration_vehicles", "window", "rollout_bins"):
        if key in grid and grid[key] < 1:
            raise NavGridError(f"grid.{key}: must be >= 1, got {grid[key]}")
    if grid.get("rollout_regime_pings", 0) != 0 and grid["rollout_regime_pings"] < 2:
        raise NavGridError(
            f"grid.rollout_regime_pings: must be 0 (bins by the last window's amplitude) or >= 2, "
            f"got {grid['rollout_regime_pings']}"
        )
    if not grid["duration_s"] > 0:
        raise NavGridError(f"grid.duration_s: must be > 0, got {grid['duration_s']}")
    unknown = sorted(set(grid) - GRID_KEYS)
    if unknown:
        raise NavGridError(f"grid: unknown key(s) {unknown} (known: {sorted(GRID_KEYS)})")
    bad = sorted(set(grid.get("modes", MODES)) - set(MODES))
    if bad:
        raise NavGridError(f"grid.modes: unknown {bad} (known: {list(MODES)})")
    from auvsim.sensors.imu import IMU_PRESETS

    grades = sorted(set(imu_grades(grid)) - set(IMU_PRESETS))
    if grades:
        raise NavGridError(f"grid.imus: unknown IMU grade(s) {grades} (known: {sorted(IMU_PRESETS)})")
    for key in ("accel_sigma_mps2", "heading_sigma_deg"):
        for name, sigma in grid.get(key, {}).items():
            if not (isinstance(sigma, (int, float)) and not isinstance(sigma, bool) and sigma > 0):
                raise NavGridError(f"grid.{key}.{name}: must be a number > 0, got {sigma!r}")
    for key, hi in (("dvl_noise_mps", 1.0), ("dvl_sigma_scale", 100.0)):
        if key in grid and not 0 < grid[key] <= hi:
            raise NavGridError(f"grid.{key}: must be > 0 and <= {hi:g}, got {grid[key]}")
    for key in ("initial_attitude_error_deg", "initial_tilt_error_deg"):
        if key in grid and not abs(grid[key]) <= 30:
            raise NavGridError(f"grid.{key}: must be within ±30 deg (a small-angle error state), got {grid[key]}")
    if not grid.get("heading_rate_hz", 1.0) > 0:
        raise NavGridError(f"grid.heading_rate_hz: must be > 0, got {grid['heading_rate_hz']}")
    dur, start = float(grid["duration_s"]), float(grid["outage_start_s"])
    for L in grid["outages_s"]:
        if not (isinstance(L, (int, float)) and L > 0) or start + L > dur:
            raise NavGridError(
                f"grid.outages_s: an outage of {L} s starting at {start:g} s does not fit in duration_s = {dur:g}"
            )
    return grid


def initial_errors(grid: dict) -> tuple[np.ndarray, np.ndarray]:
    """The normal-operation filter's start errors: velocity [3] (m/s, NED; initial_velocity_error_mps
    split equally over the axes) and attitude [3] (rad, a rotation vector in NED: initial_tilt_error_deg
    about north and about east, a tilt, and initial_attitude_error_deg about down, in heading)."""
    tilt = np.deg2rad(float(grid.get("initial_tilt_error_deg", 0.0)))
    return (
        np.full(3, float(grid.get("initial_velocity_error_mps", 0.2)) / np.sqrt(3)),
        np.array([tilt, tilt, np.deg2rad(float(grid.get("initial_attitude_error_deg", 1.0)))]),
    )


def heading_sigma_deg(grid: dict, grade: str) -> float | None:
    """The heading reference's σ [deg] for an IMU grade (grid.heading_sigma_deg, else
    aiding.HEADING_SIGMA_DEG; 1 deg for a grade in neither); None with heading_aid = false."""
    if grid.get("heading_aid", True) is False:
        return None
    return float(grid.get("heading_sigma_deg", {}).get(grade, HEADING_SIGMA_DEG.get(grade, 1.0)))


def imu_grades(grid: dict) -> list[str]:
    """The grid's IMU grades: `imus`, else [`imu`], else the tactical grade."""
    return list(grid.get("imus") or [grid.get("imu", "tactical")])


def _kinds(maneuver: str) -> list[str]:
    """The library maneuvers a grid's maneuver entry flies: "zigzag" one, "a+b+c" a mix, "mixed"
    every maneuver a default random mission draws (auvsim.guidance.maneuvers.random_kinds)."""
    if str(maneuver) == "mixed":
        return random_kinds(default_only=True)
    return [k.strip() for k in str(maneuver).split("+")]


def _dataset(
    grid: dict, maneuvers: list, grade: str, path: Path, trajectories: int, duration_s: float, seed: int
) -> Path:
    """A dataset of the grid's preset flying `maneuvers` with the IMU `grade`, without DVL outages
    (with the DVL's horizontal noise `dvl_noise_mps` where the grid sets it)."""
    from auvsim.data.config import load_preset
    from auvsim.data.generate import generate

    cfg = load_preset(grid.get("preset", "quick"))
    cfg["dataset"].update(trajectories=trajectories, batch_size=trajectories, duration_s=duration_s, seed=seed)
    cfg["mission"]["maneuvers"] = list(maneuvers)
    cfg["imu"] = {"preset": grade}
    cfg.setdefault("dvl", {}).pop("outages", None)
    if "dvl_noise_mps" in grid:
        cfg["dvl"]["horizontal_noise_mps"] = float(grid["dvl_noise_mps"])
    generate(cfg, path, progress=False)
    return path


def _estimators(specs) -> dict:
    out = {"zero": ZeroPredictor(), "ls4": LeastSquares(4)}
    for spec in specs:
        est = load_estimator(spec)
        check_label(est, str(spec), "vdot_b")
        name = getattr(est, "name", str(spec))
        out[str(spec) if name in out else name] = est  # two checkpoints of one name: the second by its path
    return out


#: the calibration set's seed: the grid's plus this (its trajectories are not the scenarios')
CALIBRATION_SEED_OFFSET = 1_000_003


def calibrate_sigmas(grid: dict, est_specs, folder: Path) -> tuple[dict, dict, dict]:
    """({estimator name: vdot_b RMSE [m/s²], all axes pooled}, {estimator name: RolloutSigma},
    {estimator name: (lag [s], RMSE there [m/s²])}) on a calibration set of the grid's vehicle and
    maneuvers (calibration_vehicles per maneuver, default vehicles) drawn with seed +
    CALIBRATION_SEED_OFFSET, never the
    scenarios themselves: each estimator's own error statistics. The RMSE is against the true vdot_b
    at each window's newest ping: the σ of its accel update in an outage (with rollout_sigma =
    false also the growth per second of its bridge σ). The lag is how long before its newest DVL
    sample its vdot_b holds (navigation.timing.calibrate_lag; none for zero, and none with
    align_estimates = false), the RMSE there the σ of its accel update in normal operation, applied
    at that time. The rollout σ(τ) (navigation.rollout: the estimator fed its own output over the
    longest outage) is its bridge σ, on the same set, or with calibration_per_maneuver on a second
    one that flies each maneuver alone, as the scenarios do (as many per maneuver, seeds after the
    first set's): random missions drawing all maneuvers hold no long straight run. Trajectories of
    max(200 s, the longest outage + 100 s)."""
    from auvsim.data.reader import open_dataset
    from auvsim.data.windows import load_windows
    from auvsim.navigation.rollout import rollout_sigma

    per_maneuver = int(grid.get("calibration_vehicles", grid["vehicles"]))
    n = per_maneuver * len(grid["maneuvers"])
    seed = int(grid.get("seed", 0)) + CALIBRATION_SEED_OFFSET
    horizon = max([float(L) for L in grid.get("outages_s", [])], default=0.0)
    rollouts = grid.get("rollout_sigma", True) and horizon > 0
    duration = min(float(grid["duration_s"]), max(200.0, horizon + 100.0) if rollouts else 200.0)
    kinds = sorted({k for m in grid["maneuvers"] for k in _kinds(m)})
    path = _dataset(grid, kinds, "tactical", folder / "calibration.h5", n, duration, seed)
    rmse, rollout, timing = {}, {}, {}
    align = grid.get("align_estimates", True)
    with open_dataset(path) as ds:
        runs, truths = truth_runs(ds)
        roll_runs = runs
        if rollouts and grid.get("calibration_per_maneuver", False):  # each maneuver alone, as the scenarios
            roll_runs = []
            for i, m in enumerate(grid["maneuvers"]):
                p = folder / f"calibration_{m}.h5"
                _dataset(grid, _kinds(m), "tactical", p, per_maneuver, duration, seed + 1 + i)
                with open_dataset(p) as dm:
                    roll_runs += truth_runs(dm)[0]
        for name, est in _estimators(est_specs).items():
            window = int(getattr(est, "window", None) or grid.get("window", 4))
            w = load_windows(ds, None, window, "vdot_b")
            a, ok = est.predict(w.X, w.t, w.valid)
            ok = np.asarray(ok, bool)
            if not ok.any():
                raise NavGridError(f"estimator {name!r} answered none of the {len(ok)} calibration windows")
            lag, at_lag, rmse[name] = calibrate_lag(a, ok, w.t[:, -1], w.tid, truths)
            # zero's estimate holds at no time in particular, nor one that answers 0 without a context
            if align and name != "zero" and not getattr(est, "needs_context", False):
                timing[name] = (lag, at_lag)
            if rollouts:
                bins = int(grid.get("rollout_bins", 3))
                pings = grid.get("rollout_regime_pings") or None  # 0: by the last window's amplitude
                room = duration - max(window, pings or 0) - 20.0
                if pings is not None and room < 10.0:
                    raise NavGridError(
                        f"grid.rollout_regime_pings: {pings} pings before each rollout start leave no room for a "
                        f"rollout on the {duration:g} s calibration trajectories"
                    )
                rollout[name] = rollout_sigma(
                    est.predict,
                    roll_runs,
                    window,
                    min(horizon, room),
                    bins=bins,
                    regime_pings=pings,
                    context=accepts_context(est),
                )
    return rmse, rollout, timing


def truth_runs(ds) -> tuple[list, dict]:
    """([(DVL stamps, measured body velocity, true body velocity at the stamps, the filter's context
    on it: rollout.ImuContext)] per trajectory of an open dataset, {tid: truth group})."""
    from auvsim.navigation.rollout import ImuContext

    runs, truths = [], {}
    for tid in ds.trajectories():
        d = ds.load(tid, groups=("dvl", "truth", "imu"))
        tr, dv, imu = d["truth"], d["dvl"], d["imu"]
        truths[tid] = tr
        context = ImuContext(
            imu["time_s"], imu["specific_force_mps2"], imu["angular_rate_radps"], tr["time_s"], tr["q_nb"]
        )
        runs.append((dv["time_s"], dv["velocity_body_mps"], truth_at(tr, dv["time_s"], "v_b_mps"), context))
    return runs, truths


def _runs(grid: dict, ests: dict, truth_label, modes) -> list:
    """(mode, estimator name, predict, truth label) of each filter run for these modes."""
    runs = []
    for mode in modes:
        if mode in ("ins_only", "dvl_aided"):
            runs.append((mode, "none", None, None))
            continue
        runs.append((mode, "truth", None, truth_label))
        for name in grid.get("estimators", ["zero", "ls4"]) + [n for n in ests if n not in ("zero", "ls4")]:
            if name == "truth":
                continue
            if name not in ests:
                raise NavGridError(f"grid.estimators: unknown {name!r} (known: truth, {', '.join(ests)})")
            runs.append((mode, name, ests[name].predict, None))
    return runs


@contextlib.contextmanager
def one_torch_thread():
    """torch (where an estimator loaded it) on one intra-op thread inside the block, restored after:
    the filter asks a learned estimator for one window at a time, where more threads gain nothing
    alone and contend beside a second worker (a single-window hybrid call then took about 4 times
    as long; benchmarks/navigation_update.py times it alone)."""
    torch = sys.modules.get("torch")
    if torch is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def filter_config(grid: dict, cfg):
    """The filter of a grid's runs: tuned to the dataset's sensors (navigation.tuning.nav_config), its
    DVL beam σ times `dvl_sigma_scale`, with the grid's gate and bridge switches."""
    tuned = nav_config(cfg)
    return dataclasses.replace(
        tuned,
        beam_sigma=tuned.beam_sigma * float(grid.get("dvl_sigma_scale", 1.0)),
        innovation_gate=None if grid.get("innovation_gate") is False else CHI2,
        bridge_correlated=grid.get("bridge_correlated", True),
        bridge_clone=grid.get("bridge_clone", True),
    )


def run_scenario(args) -> list[dict]:
    """All outages x modes x estimators on one trajectory (a worker's unit), and normal operation."""
    grid, path, tid, scenario, grade, est_specs, calibrated, rollouts, timing = args
    from auvsim.data.reader import open_dataset

    with open_dataset(path) as ds:
        cfg, traj = ds.settings, ds.load(tid)
    nc = filter_config(grid, cfg)
    ests = _estimators(est_specs)
    override = grid.get("accel_sigma_mps2", {})
    sigmas = {"truth": 0.003, **calibrated, **override}
    # normal operation: each estimate at the time it holds, with its error there
    lags = {name: lag for name, (lag, _) in timing.items()}
    sigmas_normal = {**sigmas, **{name: sig for name, (_, sig) in timing.items()}, **override}
    tr = traj["truth"]
    truth_label = traj["dvl"]["vdot_b_mps2"]
    start = float(grid["outage_start_s"])
    modes = [m for m in grid.get("modes", MODES) if m != "dvl_aided"]
    cases = [(float(L), modes) for L in grid["outages_s"]]
    if grid.get("normal_operation", True):
        cases.append((0.0, ["dvl_aided", "accel_update"]))
    err0 = initial_errors(grid)
    sigma_deg = heading_sigma_deg(grid, grade)
    heading = None
    if sigma_deg is not None:  # its own stream per scenario and grade
        rng = np.random.default_rng(
            np.random.SeedSequence(int(grid.get("seed", 0)), spawn_key=(zlib.crc32(f"{scenario}/{grade}".encode()),))
        )
        heading = heading_reference(tr, np.deg2rad(sigma_deg), float(grid.get("heading_rate_hz", 1.0)), rng)
    rows = []
    with one_torch_thread():  # the filter asks for one window at a time
        for L, case_modes in cases:
            normal = L == 0.0
            a, b = (0.0, start) if normal else (start, start + L)
            for mode, name, est, lab in _runs(grid, ests, truth_label, case_modes):
                # each estimator gets the window length it was built for (CNN-LSTM: its training window)
                win = int(getattr(ests.get(name), "window", None) or grid.get("window", 4))
                lag = lags.get(name) if normal else None
                sigma = (sigmas_normal if normal else sigmas).get(name)
                r = run_filter(
                    traj,
                    nc,
                    outage=None if normal else (a, b),
                    mode=mode,
                    estimator=est,
                    label_truth=lab,
                    window=win,
                    stop_s=b + 0.5,
                    accel_sigma=sigma,
                    bridge_sigma_rate=calibrated.get(name) if name != "truth" else None,
                    bridge_sigma=rollouts.get(name),
                    hold_sigma=hold_sigma(grid, name, rollouts),
                    accel_lag_s=lag,
                    initial_error=err0 if normal else None,
                    heading=heading,
                )
                m = score_run(r, tr, a, b)
                m["bridge_z2"] = bridge_z2(r, tr, nc.bridge_clone) if mode == "bridge" else None
                vel_err, t_in = m.pop("_vel_error"), m.pop("_t")
                above = np.nonzero(vel_err > CONVERGED_MPS)[0]
                m["convergence_s"] = (float(t_in[above[-1]] - t_in[0]) if len(above) else 0.0) if normal else None
                rows.append(
                    {"scenario": scenario, "imu_grade": grade, "estimator": name, "nav_mode": mode, "outage_s": L}
                    | {"heading_sigma_deg": sigma_deg, "estimator_sigma_mps2": sigma, "estimator_lag_s": lag}
                    | m
                )
    return rows


def hold_sigma(grid: dict, name: str, rollouts: dict):
    """The zero predictor's rollout σ for an estimator's bridge to fall back to (bridge_fallback), or
    None: only an estimator with its own measured rollout σ falls back, not zero itself, not the truth
    (whose bridge σ is its integration error, far below zero's rollout error)."""
    if grid.get("bridge_fallback", True) is False or name in ("zero", "truth") or name not in rollouts:
        return None
    return rollouts.get("zero")


def run_navigation_grid(grid: dict, est_specs, out: Path, workers: int = 1) -> list[dict]:
    t0 = time.perf_counter()
    check_grid(grid)
    _estimators(est_specs)  # refuse a bad spec before simulating
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    seed = int(grid.get("seed", 0))
    with tempfile.TemporaryDirectory() as d:
        calibrated, rollouts, timing = (
            calibrate_sigmas(grid, est_specs, Path(d)) if grid.get("calibrate_sigma", True) else ({}, {}, {})
        )
        jobs = []
        for m in grid["maneuvers"]:
            for grade in imu_grades(grid):
                n = int(grid["vehicles"])
                p = _dataset(grid, _kinds(m), grade, Path(d) / f"{m}_{grade}.h5", n, float(grid["duration_s"]), seed)
                jobs += [
                    (grid, p, f"{i:06d}", f"{m}/{i}", grade, list(est_specs), calibrated, rollouts, timing)
                    for i in range(n)
                ]
        rows = []
        with console.progress(total=len(jobs), desc="navigation", unit="scenarios") as bar:
            if workers > 1:
                import multiprocessing as mp
                from concurrent.futures import ProcessPoolExecutor

                with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
                    for r in pool.map(run_scenario, jobs):  # in order, as they finish
                        rows += r
                        bar.update()
            else:
                for job in jobs:
                    rows += run_scenario(job)
                    bar.update()
    wall = time.perf_counter() - t0
    data = {
        "grid": grid,
        "wall_s": wall,
        "estimators": list(est_specs),
        "calibrated_sigma_mps2": calibrated,
        "calibrated_timing": {k: {"lag_s": lag, "sigma_mps2": sig} for k, (lag, sig) in timing.items()},
        "rollout_sigma_mps": {k: _rollout_table(r) for k, r in rollouts.items()},
        "rows": rows,
    }
    (out / "results.json").write_text(jsonio.dumps(data, indent=2))
    from .navigation_report import figure, report

    figure(rows, out / "position_error.png")
    text = report(rows, grid, wall, est_specs, calibrated, data["rollout_sigma_mps"], data["calibrated_timing"])
    (out / "report.md").write_text(text)
    return rows


#: the times [s] since the last measured ping before the outage at which reports give a rollout σ
ROLLOUT_TAUS = (5.0, 30.0, 120.0, 300.0)


def _rollout_table(r) -> dict:
    return {"starts": r.starts, **{f"{tau:g}": r(tau) for tau in ROLLOUT_TAUS}}
