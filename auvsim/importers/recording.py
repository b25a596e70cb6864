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
import os
from pathlib import Path

import numpy as np

from auvsim import frames
from auvsim.data.labels import differentiated_labels
from auvsim.data.schema import (
    annotate_dataset,
    attach_time_scale,
    field_docs,
    open_for_writing,
    write_root_attributes,
)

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


def check_plausible(dvl: dict, truth: dict, angle_unit: str) -> None:
    """Refuse recordings whose units are evidently not the ones declared: too few rows,
    sampling intervals outside PLAUSIBLE_INTERVAL_S (time in ms?), roll or pitch beyond ±90°
    (degrees read as radians?), DVL speed far from the navigation speed (mm/s, cm/s?)."""
    for name, rec in (("DVL", dvl), ("truth", truth)):
        n = len(rec["time_s"])
        if n < 3:
            raise RecordingError(f"{name}: {n} data row(s); a recording needs at least 3")
        dt = float(np.median(np.diff(rec["time_s"])))
        lo, hi = PLAUSIBLE_INTERVAL_S
        if not lo <= dt <= hi:
            raise RecordingError(
                f"{name} time: median sampling interval {dt:g} s is outside [{lo:g}, {hi:g}] s "
                "(time in milliseconds, or another unit?)"
            )
    k = 1.0 if angle_unit == "rad" else np.pi / 180
    for col in ("roll", "pitch"):
        worst = float(np.max(np.abs(truth[col]))) * k
        if worst > np.pi / 2 + 1e-6:
            raise RecordingError(
                f"truth {col}: {worst:.3g} rad exceeds 90 degrees "
                f"(angles declared in {angle_unit}; are they in the other unit?)"
            )
    nav = float(np.median(np.sqrt(truth["vn"] ** 2 + truth["ve"] ** 2 + truth["vd"] ** 2)))
    speed = np.sqrt(dvl["vx"] ** 2 + dvl["vy"] ** 2 + dvl["vz"] ** 2)
    if not np.isfinite(speed).any():
        raise RecordingError("DVL: every row is a dropout (no finite velocity)")
    dv = float(np.nanmedian(speed))
    if nav > 0.2 and not 0.5 <= dv / nav <= 2.0:
        raise RecordingError(
            f"DVL speed (median {dv:.3g}) is {dv / nav:.3g} x the navigation speed "
            f"(median {nav:.3g} m/s): are the DVL velocities in m/s?"
        )


def build_trajectory(dvl: dict, truth: dict, angle_unit: str = "rad") -> dict:
    """Arrays of one trajectory in the dataset layout: {"truth": {...}, "dvl": {...}}."""
    check_plausible(dvl, truth, angle_unit)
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
) -> None:
    """Write {id: arrays} with {id: split} as a complete dataset file (atomic rename). `labels`
    (root attribute) names the labels the file holds, "none" for DVL data only; `attrs`
    {id: {name: value}} adds trajectory attributes; `extra_docs` {group: {name: (unit, frame, text)}}
    documents fields beyond the generator's."""
    docs = field_docs()
    out = Path(out)
    tmp = out.with_name(out.name + ".partial")
    out.parent.mkdir(parents=True, exist_ok=True)
    with open_for_writing(tmp) as f:
        write_root_attributes(f, json.dumps({"source": source}, sort_keys=True), -1, splits, labels)
        for tid, groups in trajectories.items():
            g = f.create_group(f"trajectories/{tid}")
            g.attrs["vehicle"] = source.get("vehicle", "unknown")
            g.attrs["mission"] = json.dumps({"name": source.get("name", "recording"), "id": tid})
            g.attrs["seed"] = "-1"
            t = groups["truth" if "truth" in groups else "dvl"]["time_s"]
            g.attrs["duration_s"] = float(t[-1] - t[0])
            g.attrs["split"] = splits[tid]
            for k, v in (attrs or {}).get(tid, {}).items():
                g.attrs[k] = v
            for gname, arrays in groups.items():
                sub = g.create_group(gname)
                for k, v in arrays.items():
                    v = np.asarray(v)
                    v = v.astype(np.uint8) if v.dtype == bool else v
                    d = sub.create_dataset(k, data=v, compression="gzip", shuffle=True, fletcher32=True)
                    annotate_dataset(
                        d, *(docs.get(gname, {}).get(k) or (extra_docs or {}).get(gname, {}).get(k, ("-", "-", "")))
                    )
                attach_time_scale(sub)
            g.attrs["complete"] = True
        f.attrs["n_trajectories"] = len(trajectories)
        f.attrs["complete"] = True
    os.replace(tmp, out)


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
