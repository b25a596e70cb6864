"""A recorded trajectory (sea data, a user's log) in the auvsim dataset layout, and the file it goes into.

Truth comes from the navigation solution: latitude/longitude/altitude to a
local NED frame (tangent plane at the first fix, WGS-84 radii, origin at the
sea surface: down = −altitude) or NED positions directly; ZYX Euler angles to
C_nb and q_nb; body velocity v_b = C_nbᵀ v_NED. Both acceleration labels are
differentiated from the navigation velocity (auvsim.data.labels). The DVL
velocity is taken in body FRD at its own stamps; truth is linearly
interpolated to those stamps when the two time bases differ. Recordings whose
units are evidently not the declared ones are refused (check_plausible).
Every problem raises RecordingError naming the file, column or row.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from auvsim import console, frames
from auvsim.data.labels import differentiated_labels
from auvsim.data.schema import write_root_attributes
from auvsim.data.store import write_recording
from auvsim.data.writers import DatasetFile

LOG = console.logger("import")
WGS84_A = 6378137.0
WGS84_E2 = 6.69437999014e-3


class RecordingError(ValueError):
    """Input that cannot be imported; the message names the file, column or row."""


def lla_to_ned(lat, lon, alt):
    """Local NED [K, 3] (m) on the tangent plane at the first fix; down = −altitude."""
    lat0, lon0 = lat[0], lon[0]
    s = np.sin(lat0)
    rn = WGS84_A / np.sqrt(1 - WGS84_E2 * s * s)
    rm = WGS84_A * (1 - WGS84_E2) / (1 - WGS84_E2 * s * s) ** 1.5
    return np.column_stack([(lat - lat0) * rm, (lon - lon0) * rn * np.cos(lat0), -alt])


#: plausible sampling intervals of a navigation or DVL recording [s]
PLAUSIBLE_INTERVAL_S = (1e-3, 60.0)
#: the largest acceleration [m/s²] (99th percentile of |Δv/Δt| between rows) an AUV's navigation
#: solution plausibly shows; sea-state heave stays below 1 m/s², manoeuvres below 0.5
MAX_NAV_ACCEL_MPS2 = 2.0
#: the same for the DVL velocity, whose 0.02 m/s noise at 1 Hz adds about 0.03 m/s²
MAX_DVL_ACCEL_MPS2 = 5.0
#: the largest attitude rate [deg/s] (99th percentile of roll, pitch, yaw rates between rows)
MAX_ATTITUDE_RATE_DEGPS = 60.0


#: the --force option of the importers
FORCE_HELP = "import a recording whose units look implausible (accelerations, rates, speeds), with a warning"


def add_split_options(ap, what: str, train: str = "", test: str = "") -> None:
    """The importers' --train/--val/--test (1-based numbers of `what`), --overwrite and --force."""
    every = " (none given: all)" if not train else ""
    ap.add_argument("--train", default=train, help=f"{what} (1-based, e.g. 1-7) for training{every}")
    ap.add_argument("--val", default="")
    ap.add_argument("--test", default=test)
    ap.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    ap.add_argument("--force", action="store_true", help=FORCE_HELP)


def import_summary(out, trajs: dict, split_of: dict, labels: str, **more) -> dict:
    """What an importer wrote: the file, counts, labels, dropouts (DVL pings without bottom lock), splits."""
    return {
        "file": str(out),
        "trajectories": len(trajs),
        "labels": labels,
        **more,
        "dropouts": int(sum(int((t["dvl"]["bottom_lock"] == 0).sum()) for t in trajs.values())),
        "splits": {s: sum(v == s for v in split_of.values()) for s in ("train", "val", "test")},
    }


def _p99_rate(x: np.ndarray, t: np.ndarray) -> float:
    """99th percentile of |Δx/Δt| between consecutive rows where both are finite (x [K] or [K, n])."""
    x = np.asarray(x, float).reshape(len(t), -1)
    dt = np.diff(t)
    d = np.linalg.norm(np.diff(x, axis=0), axis=1)
    ok = np.isfinite(d) & (dt > 0)
    return float(np.percentile(d[ok] / dt[ok], 99)) if ok.sum() >= 3 else 0.0


def check_plausible(dvl: dict, truth: dict, angle_unit: str, force: bool = False) -> list[str]:
    """Refuse recordings whose units are evidently not the ones declared: sampling intervals outside
    PLAUSIBLE_INTERVAL_S (time in ms?), roll or pitch beyond ±90° (degrees read as radians?), DVL speed
    far from the navigation speed (mm/s, cm/s?), accelerations implied by the time base beyond
    MAX_NAV_ACCEL_MPS2 / MAX_DVL_ACCEL_MPS2 and attitude rates beyond MAX_ATTITUDE_RATE_DEGPS (a time
    or angle unit off by 1000 or 57). With force, these become warnings (returned and logged); too
    few rows, or a DVL with no finite velocity, are refused always."""
    problems = []
    for name, rec in (("DVL", dvl), ("truth", truth)):
        n = len(rec["time_s"])
        if n < 3:
            raise RecordingError(f"{name}: {n} data row(s); a recording needs at least 3")
        dt = float(np.median(np.diff(rec["time_s"])))
        lo, hi = PLAUSIBLE_INTERVAL_S
        if not lo <= dt <= hi:
            problems.append(
                f"{name} time: median sampling interval {dt:g} s is outside [{lo:g}, {hi:g}] s "
                "(time in milliseconds, or another unit?)"
            )
    k = 1.0 if angle_unit == "rad" else np.pi / 180
    for col in ("roll", "pitch"):
        worst = float(np.max(np.abs(truth[col]))) * k
        if worst > np.pi / 2 + 1e-6:
            problems.append(
                f"truth {col}: {worst:.3g} rad exceeds 90 degrees "
                f"(angles declared in {angle_unit}; are they in the other unit?)"
            )
    nav = float(np.median(np.sqrt(truth["vn"] ** 2 + truth["ve"] ** 2 + truth["vd"] ** 2)))
    speed = np.sqrt(dvl["vx"] ** 2 + dvl["vy"] ** 2 + dvl["vz"] ** 2)
    if not np.isfinite(speed).any():
        raise RecordingError("DVL: every row is a dropout (no finite velocity)")
    dv = float(np.nanmedian(speed))
    if nav > 0.2 and not 0.5 <= dv / nav <= 2.0:
        problems.append(
            f"DVL speed (median {dv:.3g}) is {dv / nav:.3g} x the navigation speed "
            f"(median {nav:.3g} m/s): are the DVL velocities in m/s?"
        )
    t = np.asarray(truth["time_s"], float)
    a_nav = _p99_rate(np.column_stack([truth["vn"], truth["ve"], truth["vd"]]), t)
    if a_nav > MAX_NAV_ACCEL_MPS2:
        problems.append(
            f"truth: the velocities and the time base imply accelerations of {a_nav:.3g} m/s² (99th "
            f"percentile), more than an AUV's {MAX_NAV_ACCEL_MPS2:g}: is the time in the unit declared, "
            "and the velocity in m/s?"
        )
    a_dvl = _p99_rate(np.column_stack([dvl["vx"], dvl["vy"], dvl["vz"]]), np.asarray(dvl["time_s"], float))
    if a_dvl > MAX_DVL_ACCEL_MPS2:
        problems.append(
            f"DVL: the velocities and the time base imply accelerations of {a_dvl:.3g} m/s² (99th "
            f"percentile), more than {MAX_DVL_ACCEL_MPS2:g}: is the DVL time in the unit declared?"
        )
    for col in ("roll", "pitch", "yaw"):
        rate = np.degrees(_p99_rate(np.unwrap(np.asarray(truth[col], float) * k), t))
        if rate > MAX_ATTITUDE_RATE_DEGPS:
            problems.append(
                f"truth {col}: rates of {rate:.3g} deg/s (99th percentile), more than {MAX_ATTITUDE_RATE_DEGPS:g}: "
                f"are the angles in {angle_unit} and the time in the unit declared?"
            )
    if problems and not force:
        raise RecordingError(
            problems[0]
            + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else "")
            + "; pass --force to import it anyway"
        )
    for p in problems:
        LOG.warning(f"warning: {p} (imported anyway: --force)")
    return problems


def build_trajectory(dvl: dict, truth: dict, angle_unit: str = "rad", force: bool = False) -> dict:
    """Arrays of one trajectory in the dataset layout: {"truth": {...}, "dvl": {...}}; force: implausible
    units are warned about instead of refused (check_plausible)."""
    check_plausible(dvl, truth, angle_unit, force)
    k = 1.0 if angle_unit == "rad" else np.pi / 180
    t = truth["time_s"]
    eul = np.column_stack([truth["roll"], truth["pitch"], truth["yaw"]]) * k
    v_ned = np.column_stack([truth["vn"], truth["ve"], truth["vd"]])
    pos = (
        lla_to_ned(truth["lat"] * k, truth["lon"] * k, truth["alt"])
        if "lat" in truth
        else np.column_stack([truth["north"], truth["east"], truth["down"]])
    )
    C = frames.euler_to_rotmat(eul[:, 0], eul[:, 1], eul[:, 2])
    v_b = frames.apply_T(C, v_ned)
    vdot_b, a_inertial_b = differentiated_labels(t, C, v_ned)
    tr = {
        "time_s": t,
        "pos_ned_m": pos,
        "q_nb": frames.euler_to_quat(eul[:, 0], eul[:, 1], eul[:, 2]),
        "euler_rad": eul,
        "v_b_mps": v_b,
        "vdot_b_mps2": vdot_b,
        "a_inertial_b_mps2": a_inertial_b,
    }
    td = dvl["time_s"]
    if td[0] < t[0] - 1e-9 or td[-1] > t[-1] + 1e-9:
        raise RecordingError(f"DVL stamps [{td[0]}, {td[-1]}] s reach outside the truth [{t[0]}, {t[-1]}] s")
    same = len(td) == len(t) and np.allclose(td, t, atol=1e-9)
    at = (lambda x: x) if same else (lambda x: np.column_stack([np.interp(td, t, c) for c in np.atleast_2d(x.T)]))
    v_dvl = np.column_stack([dvl["vx"], dvl["vy"], dvl["vz"]])
    dv = {
        "time_s": td,
        "measured_at_s": td,
        "velocity_body_mps": v_dvl,
        "velocity_dvl_mps": v_dvl,
        "bottom_lock": np.ones(len(td), np.uint8),
        "vdot_b_mps2": at(vdot_b),
        "a_inertial_b_mps2": at(a_inertial_b),
        "v_b_mps": at(v_b),
    }
    return {"truth": tr, "dvl": dv}


def write_dataset(
    out,
    trajectories: dict,
    splits: dict,
    source: dict,
    labels: str = "vdot_b,a_inertial_b",
    attrs: dict | None = None,
    extra_docs: dict | None = None,
    time_units: dict | None = None,
) -> None:
    """Write {id: arrays} with {id: split} as a complete dataset file, through generation's file
    (data.writers.DatasetFile: OUT.partial, renamed when complete) and store (store.write_recording).
    `labels` (root attribute) names the labels the file holds, "none" for DVL data only; `attrs`
    {id: {name: value}} adds trajectory attributes; `time_units` {id: CF units} the time stamps' units
    of recordings with a real clock; `extra_docs` {group: {name: (unit, frame, text)}}
    documents fields beyond the generator's."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    output = DatasetFile(out.with_name(out.name + ".partial"), "w")
    try:
        write_root_attributes(output.f, json.dumps({"source": source}, sort_keys=True), -1, splits, labels)
        for tid, groups in trajectories.items():
            t = groups["truth" if "truth" in groups else "dvl"]["time_s"]
            own = {
                "vehicle": source.get("vehicle", "unknown"),
                "mission": json.dumps({"name": source.get("name", "recording"), "id": tid}),
                "seed": "-1",
                "duration_s": float(t[-1] - t[0]),
                "split": splits[tid],
                **(attrs or {}).get(tid, {}),
            }
            write_recording(output.f, tid, groups, own, extra_docs, (time_units or {}).get(tid))
        output.complete(len(trajectories), out)
    finally:
        output.close()


def parse_ranges(text: str) -> list[int]:
    """'1-7' or '1,3,5-6' -> list of ints ('' -> [])."""
    out = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        a, _, b = part.partition("-")
        try:
            lo, hi = int(a), int(b or a)
        except ValueError:
            raise RecordingError(f"{part!r} is not a trajectory number or a range such as 1-7") from None
        if lo < 1 or hi < lo:
            raise RecordingError(f"{part!r}: need 1 <= first <= last")
        out.extend(range(lo, hi + 1))
    return out
