"""Import real recordings into the auvsim dataset format: the Snapir A-KIT layout and generic CSV.

    python -m auvsim.importers.snapir --root ../shared/data/snapir_akit --out data/snapir.h5

Truth comes from the navigation solution: latitude/longitude/altitude to a
local NED frame (tangent plane at the first fix, WGS-84 radii, origin at the
sea surface: down = −altitude), ZYX Euler angles to C_nb and q_nb, body
velocity v_b = C_nbᵀ v_NED. Both acceleration labels are differentiated from
the navigation velocity with second-order central differences on the actual
time stamps (numpy.gradient; first-order one-sided at the two ends):
  vdot_b       = d/dt (C_nbᵀ v_NED)
  a_inertial_b = C_nbᵀ · d/dt (v_NED)
The DVL columns are taken as the DVL velocity in body FRD at their own stamps;
truth is linearly interpolated to those stamps when the two time bases differ.
Missing columns, NaNs and non-monotonic time stamps raise SeaDataError.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import sys
import warnings
from pathlib import Path

import h5py
import numpy as np

from auvsim import __version__, frames
from auvsim.data.generate import FIELD_DOCS
from auvsim.data.schema import FORMAT_NAME, FORMAT_VERSION, annotate_dataset, attach_time_scale

WGS84_A = 6378137.0
WGS84_E2 = 6.69437999014e-3


class SeaDataError(ValueError):
    """A recording that cannot be imported; the message names the file, column and row."""


#: the Snapir A-KIT CSV layout (shared/data/snapir_akit/README.md)
SNAPIR_MAPPING = {
    "dvl": {"time_s": "Time [s]", "vx": "DVL X [m/s]", "vy": "DVL Y [m/s]", "vz": "DVL Z [m/s]"},
    "truth": {"time_s": "Time [s]", "lon": "Longitude [rad]", "lat": "Latitude [rad]", "alt": "Altitude [m]",
              "vn": "V North [m/s]", "ve": "V East [m/s]", "vd": "V Down [m/s]",
              "roll": "Roll [rad]", "pitch": "Pitch [rad]", "yaw": "Yaw [rad]"},
    "angle_unit": "rad",
}


def read_csv(path: Path, columns: dict) -> dict:
    """Columns of a CSV file with a header row, as float arrays keyed by our names."""
    path = Path(path)
    if not path.exists():
        raise SeaDataError(f"{path}: no such file")
    with open(path, newline="") as fh:
        header = [h.strip() for h in fh.readline().strip().split(",")]
    missing = [c for c in columns.values() if c not in header]
    if missing:
        raise SeaDataError(f"{path}: missing column(s) {missing} (has {header})")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")   # numpy warns on a header-only file; refused below
            data = np.genfromtxt(path, delimiter=",", skip_header=1, dtype=float, invalid_raise=True)
    except ValueError as exc:
        raise SeaDataError(f"{path}: malformed rows ({exc})") from None
    if data.size == 0:
        raise SeaDataError(f"{path}: a header but no data rows")
    data = np.atleast_2d(data)
    if data.shape[1] != len(header):
        raise SeaDataError(f"{path}: rows have {data.shape[1]} values, the header names {len(header)} columns")
    out = {}
    for name, col in columns.items():
        v = data[:, header.index(col)]
        bad = np.nonzero(~np.isfinite(v))[0]
        if len(bad):
            raise SeaDataError(f"{path}: column {col!r} has NaN/inf at data row(s) {(bad + 1).tolist()[:10]}")
        out[name] = v
    t = out["time_s"]
    back = np.nonzero(np.diff(t) <= 0)[0]
    if len(back):
        raise SeaDataError(f"{path}: time stamps not strictly increasing at data row(s) {(back + 2).tolist()[:10]}")
    return out


def lla_to_ned(lat, lon, alt):
    """Local NED [K, 3] (m) on the tangent plane at the first fix; down = −altitude."""
    lat0, lon0 = lat[0], lon[0]
    s = np.sin(lat0)
    rn = WGS84_A / np.sqrt(1 - WGS84_E2 * s * s)
    rm = WGS84_A * (1 - WGS84_E2) / (1 - WGS84_E2 * s * s) ** 1.5
    return np.column_stack([(lat - lat0) * rm, (lon - lon0) * rn * np.cos(lat0), -alt])


def differentiated_labels(t_s, C_nb, v_ned_mps):
    """Both acceleration labels from sampled navigation truth, as this importer defines them:
    (vdot_b, a_inertial_b) [K, 3] in m/s², body FRD, by second-order central differences on the
    stamps t_s [K] (numpy.gradient; one-sided at the ends) of v_b = C_nbᵀ v_NED and of v_NED."""
    vdot_b = np.gradient(frames.apply_T(C_nb, v_ned_mps), t_s, axis=0)
    a_inertial_b = frames.apply_T(C_nb, np.gradient(v_ned_mps, t_s, axis=0))
    return vdot_b, a_inertial_b


#: plausible sampling intervals of a navigation or DVL recording [s]
PLAUSIBLE_INTERVAL_S = (1e-3, 60.0)


def check_plausible(dvl: dict, truth: dict, angle_unit: str) -> None:
    """Refuse recordings whose units are evidently not the ones declared: too few rows,
    sampling intervals outside PLAUSIBLE_INTERVAL_S (time in ms?), roll or pitch beyond ±90°
    (degrees read as radians?), DVL speed far from the navigation speed (mm/s, cm/s?)."""
    for name, rec in (("DVL", dvl), ("truth", truth)):
        n = len(rec["time_s"])
        if n < 3:
            raise SeaDataError(f"{name}: {n} data row(s); a recording needs at least 3")
        dt = float(np.median(np.diff(rec["time_s"])))
        lo, hi = PLAUSIBLE_INTERVAL_S
        if not lo <= dt <= hi:
            raise SeaDataError(f"{name} time: median sampling interval {dt:g} s is outside [{lo:g}, {hi:g}] s "
                               "(time in milliseconds, or another unit?)")
    k = 1.0 if angle_unit == "rad" else np.pi / 180
    for col in ("roll", "pitch"):
        worst = float(np.max(np.abs(truth[col]))) * k
        if worst > np.pi / 2 + 1e-6:
            raise SeaDataError(f"truth {col}: {worst:.3g} rad exceeds 90 degrees "
                               f"(angles declared in {angle_unit}; are they in the other unit?)")
    nav = float(np.median(np.sqrt(truth["vn"] ** 2 + truth["ve"] ** 2 + truth["vd"] ** 2)))
    speed = np.sqrt(dvl["vx"] ** 2 + dvl["vy"] ** 2 + dvl["vz"] ** 2)
    if not np.isfinite(speed).any():
        raise SeaDataError("DVL: every row is a dropout (no finite velocity)")
    dv = float(np.nanmedian(speed))
    if nav > 0.2 and not 0.5 <= dv / nav <= 2.0:
        raise SeaDataError(f"DVL speed (median {dv:.3g}) is {dv / nav:.3g} x the navigation speed "
                           f"(median {nav:.3g} m/s): are the DVL velocities in m/s?")


def build_trajectory(dvl: dict, truth: dict, angle_unit: str = "rad") -> dict:
    """Arrays of one trajectory in the dataset layout: {"truth": {...}, "dvl": {...}}."""
    check_plausible(dvl, truth, angle_unit)
    k = 1.0 if angle_unit == "rad" else np.pi / 180
    t = truth["time_s"]
    eul = np.column_stack([truth["roll"], truth["pitch"], truth["yaw"]]) * k
    v_ned = np.column_stack([truth["vn"], truth["ve"], truth["vd"]])
    pos = lla_to_ned(truth["lat"] * k, truth["lon"] * k, truth["alt"]) if "lat" in truth else \
        np.column_stack([truth["north"], truth["east"], truth["down"]])
    C = frames.euler_to_rotmat(eul[:, 0], eul[:, 1], eul[:, 2])
    v_b = frames.apply_T(C, v_ned)
    vdot_b, a_inertial_b = differentiated_labels(t, C, v_ned)
    tr = {"time_s": t, "pos_ned_m": pos, "q_nb": frames.euler_to_quat(eul[:, 0], eul[:, 1], eul[:, 2]),
          "euler_rad": eul, "v_b_mps": v_b, "vdot_b_mps2": vdot_b, "a_inertial_b_mps2": a_inertial_b}
    td = dvl["time_s"]
    if td[0] < t[0] - 1e-9 or td[-1] > t[-1] + 1e-9:
        raise SeaDataError(f"DVL stamps [{td[0]}, {td[-1]}] s reach outside the truth [{t[0]}, {t[-1]}] s")
    same = len(td) == len(t) and np.allclose(td, t, atol=1e-9)
    at = (lambda x: x) if same else (lambda x: np.column_stack([np.interp(td, t, c) for c in np.atleast_2d(x.T)]))
    v_dvl = np.column_stack([dvl["vx"], dvl["vy"], dvl["vz"]])
    dv = {"time_s": td, "measured_at_s": td, "velocity_body_mps": v_dvl, "velocity_dvl_mps": v_dvl,
          "bottom_lock": np.ones(len(td), np.uint8),
          "vdot_b_mps2": at(vdot_b), "a_inertial_b_mps2": at(a_inertial_b), "v_b_mps": at(v_b)}
    return {"truth": tr, "dvl": dv}


def import_csv(dvl_csv, truth_csv, mapping: dict) -> dict:
    """One recording from two CSV files and a column mapping (see SNAPIR_MAPPING)."""
    angle_unit = mapping.get("angle_unit", "rad")
    if angle_unit not in ("rad", "deg"):
        raise SeaDataError(f"mapping angle_unit must be 'rad' or 'deg', got {angle_unit!r}")
    need = {"time_s", "vn", "ve", "vd", "roll", "pitch", "yaw"}
    if not need <= set(mapping["truth"]) or not ({"lat", "lon", "alt"} <= set(mapping["truth"])
                                                  or {"north", "east", "down"} <= set(mapping["truth"])):
        raise SeaDataError(f"mapping['truth'] needs {sorted(need)} and lat/lon/alt or north/east/down")
    if not {"time_s", "vx", "vy", "vz"} <= set(mapping["dvl"]):
        raise SeaDataError("mapping['dvl'] needs time_s, vx, vy, vz")
    return build_trajectory(read_csv(dvl_csv, mapping["dvl"]), read_csv(truth_csv, mapping["truth"]), angle_unit)


def write_dataset(out, trajectories: dict, splits: dict, source: dict, labels: str = "vdot_b,a_inertial_b",
                  attrs: dict | None = None, field_docs: dict | None = None) -> None:
    """Write {id: arrays} with {id: split} as a complete dataset file (atomic rename). `labels`
    (root attribute) names the labels the file holds, "none" for DVL data only; `attrs`
    {id: {name: value}} adds trajectory attributes; `field_docs` {group: {name: (unit, frame, text)}}
    documents fields beyond the generator's."""
    out = Path(out)
    tmp = out.with_name(out.name + ".partial")
    out.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT_NAME
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["auvsim_version"] = __version__
        f.attrs["config"] = json.dumps({"source": source}, sort_keys=True)
        f.attrs["seed"] = -1
        f.attrs["created"] = datetime.datetime.now(datetime.timezone.utc).isoformat()
        f.attrs["splits"] = json.dumps(splits)
        f.attrs["labels"] = labels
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
                    annotate_dataset(d, *(FIELD_DOCS.get(gname, {}).get(k) or (field_docs or {}).get(gname, {}).get(
                        k, ("-", "-", ""))))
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
            raise SeaDataError(f"{part!r} is not a trajectory number or a range such as 1-7") from None
        if lo < 1 or hi < lo:
            raise SeaDataError(f"{part!r}: need 1 <= first <= last")
        out.extend(range(lo, hi + 1))
    return out


def import_snapir(root, out, train="1-7", val="", test="8-10", overwrite: bool = False) -> dict:
    """Import Snapir A-KIT trajectories (folders TrajectoryK) with the given split, through the
    shipped mapping importers/mappings/snapir_akit.toml; ids snapir01 ... by folder number."""
    from auvsim.importers.csv import RecordingError, import_csv_recordings
    from auvsim.importers.mapping import MappingError
    root = Path(root)
    if not root.is_dir():
        raise SeaDataError(f"--root {root}: no such directory")
    if not (parse_ranges(train) or parse_ranges(val) or parse_ranges(test)):
        raise SeaDataError("--train, --val and --test select no trajectories")
    try:
        return import_csv_recordings([root], "snapir_akit", out, train, val, test, overwrite,
                                     ids=lambda k, rid: f"snapir{int(rid.removeprefix('Trajectory')):02d}",
                                     source={"name": "snapir_akit", "vehicle": "snapir", "root": str(root)})
    except (RecordingError, MappingError) as exc:
        raise SeaDataError(str(exc)) from None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m auvsim.importers.snapir", description="Import Snapir A-KIT sea data.")
    ap.add_argument("--root", default="../shared/data/snapir_akit")
    ap.add_argument("--out", required=True)
    ap.add_argument("--train", default="1-7")
    ap.add_argument("--val", default="")
    ap.add_argument("--test", default="8-10")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    args = ap.parse_args(argv)
    try:
        print(json.dumps(import_snapir(args.root, args.out, args.train, args.val, args.test, args.overwrite), indent=2))
    except SeaDataError as exc:
        print(f"seadata: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
