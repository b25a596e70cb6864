"""`auvsim import pd0 FILE... --out X.h5 [--reference nav.csv --mapping map.toml]`: RDI PD0 into a dataset.

Per ensemble with a bottom track (auvsim.importers.pd0_format), in the dataset's dvl group:
  time_s, measured_at_s  seconds from the first ensemble (the clock, or ensemble
                         number x ping interval when the clock is unusable; --ping-interval-s
                         gives the interval where the file's is unusable too)
  beam_valid [J, 4]      range > 0, correlation >= the bottom-track threshold, and, in
                         beam coordinates, velocity not the bad-value flag and percent good > 0
  velocity_dvl_mps       the vehicle's velocity over ground in the DVL frame (FRD: x forward,
                         y starboard, z down), NaN without a solution
  velocity_body_mps      velocity_dvl rotated into body FRD with --mounting-rpy-deg
  bottom_lock            a velocity solution exists (>= 3 valid beams in beam coordinates)
  beam_range_m           slant range per beam (the file's vertical range / cos(beam angle)),
                         NaN where invalid; beam_vertical_range_m as read
  beam_velocity_mps      beam coordinates only: the vehicle's velocity along each beam
  error_velocity_mps     the fourth component (4-beam error velocity), NaN where absent
  instrument_{heading,pitch,roll}_deg   the instrument's attitude sensors
Sign: PD0 stores the bottom moving past the instrument; the vehicle's velocity is its
negative (Teledyne RDI, WorkHorse Commands and Output Data Format, bottom-track
velocity), applied here once.

Frames. Beam coordinates go to the instrument frame (X, Y, Z) by least squares with
the Janus geometry (PD0Reading.beam_to_instrument, RDI's transformation; 3 or 4 valid
beams); earth coordinates (east, north, up) to the instrument frame with the
attitude matrix dolfyn uses for RDI files (tested against its orientmat); ship coordinates
(starboard, forward, up: the instrument frame turned by the heading alignment EA and, where the
EX command's "use tilts" is set, levelled by pitch and roll) to the instrument frame with the same
matrix for heading EA and the tilts where they were applied (tested against dolfyn's ship-to-earth
rotation). For a DVL on an AUV the ship frame is the vehicle's when EA is the mounting's heading
offset; the ship axes are levelled, hence the tilts undone. The instrument frame goes to the DVL frame with
--inst-to-dvl (row-major 3x3), by default x = Y, y = X, z = −Z: beam 3 forward and
Z up for a downward-looking instrument, RDI's convention. That mapping is an
assumption about how the instrument sits on the vehicle: check it on a straight
run (the importer warns when the median forward velocity is negative).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from auvsim import console, frames
from auvsim.importers.csv import (
    check_output,
    labelled_trajectory,
    read_columns,
    select_splits,
    truth_columns,
)
from auvsim.importers.mapping import MappingError, load_mapping
from auvsim.importers.pd0_format import PD0Error, PD0Reading, read_pd0
from auvsim.importers.recording import RecordingError, add_split_options, write_dataset

#: instrument (X, Y, Z) -> DVL FRD for a downward-looking RDI head with beam 3 forward
INST_TO_DVL_DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
FIELD_DOCS = {
    "dvl": {
        "beam_vertical_range_m": ("m", "beam", "vertical range to the bottom per beam as the PD0 file stores it"),
        "instrument_heading_deg": ("deg", "-", "the instrument's heading sensor"),
        "instrument_pitch_deg": ("deg", "-", "the instrument's pitch sensor"),
        "instrument_roll_deg": ("deg", "-", "the instrument's roll sensor"),
        "ensemble_number": ("1", "-", "PD0 ensemble number"),
        "correlation": ("counts", "beam", "bottom-track correlation magnitude"),
        "percent_good": ("%", "beam", "bottom-track percent good (beam coordinates: per beam)"),
    }
}


def attitude_matrix(heading_deg, pitch_deg, roll_deg) -> np.ndarray:
    """[J, 3, 3] earth (east, north, up) -> instrument (X, Y, Z), as dolfyn's orientmat for RDI:
    the transpose of H(heading) P(pitch') R(roll) with RDI's gimbal-corrected pitch
    pitch' = atan(tan(pitch) cos(roll))."""
    h, p, r = (np.deg2rad(np.asarray(a, float)) for a in (heading_deg, pitch_deg, roll_deg))
    p = np.arctan(np.tan(p) * np.cos(r))
    ch, sh, cp, sp, cr, sr = np.cos(h), np.sin(h), np.cos(p), np.sin(p), np.cos(r), np.sin(r)
    z, o = np.zeros_like(h), np.ones_like(h)
    H = np.stack([np.stack([ch, sh, z], -1), np.stack([-sh, ch, z], -1), np.stack([z, z, o], -1)], -2)
    P = np.stack([np.stack([o, z, z], -1), np.stack([z, cp, -sp], -1), np.stack([z, sp, cp], -1)], -2)
    R = np.stack([np.stack([cr, z, sr], -1), np.stack([z, o, z], -1), np.stack([-sr, z, cr], -1)], -2)
    return np.swapaxes(H @ P @ R, -1, -2)


#: per-beam validity rules (--beam-validity): auvsim's own, and the one dolfyn's reading implies
VALIDITY_RULES = ("auvsim", "dolfyn")


def beam_validity(r: PD0Reading, rule: str = "auvsim") -> np.ndarray:
    """[J, 4] per-beam validity. "auvsim": range > 0, correlation >= the bottom-track threshold and,
    in beam coordinates, velocity not the bad-value flag and percent good > 0 (the module doc);
    "dolfyn": every value that is not the bad-value flag, as dolfyn keeps them (no range,
    correlation or percent-good test)."""
    if rule not in VALIDITY_RULES:
        raise RecordingError(f"--beam-validity {rule!r}: not one of {list(VALIDITY_RULES)}")
    if rule == "dolfyn":
        return ~r.bt_velocity_bad & r.has_bottom_track[:, None]
    ok = (r.bt_range_m > 0) & (r.bt_correlation >= r.bt_corr_min[:, None]) & r.has_bottom_track[:, None]
    beam = (r.coord_sys == "beam")[:, None]
    return ok & ~(beam & (r.bt_velocity_bad | (r.bt_percent_good == 0)))


def _dropped_by_rule(r: PD0Reading, valid: np.ndarray) -> str | None:
    """A note on the ensembles that dolfyn's rule would solve and the rule in force does not, and why."""
    loose = beam_validity(r, "dolfyn")  # only beam coordinates are solved from the valid beams
    lost = (r.coord_sys == "beam") & (loose.sum(axis=1) >= 3) & (valid.sum(axis=1) < 3)
    if not lost.any():
        return None
    why = []
    for what, bad in (
        ("range 0", r.bt_range_m <= 0),
        ("correlation below the threshold", r.bt_correlation < r.bt_corr_min[:, None]),
        ("percent good 0", r.bt_percent_good == 0),
    ):
        n = int((bad & loose)[lost].any(axis=1).sum())
        if n:
            why.append(f"{what} in {n}")
    return (
        f"{int(lost.sum())} ensemble(s) have no velocity under this rule that dolfyn's reading would keep "
        f"({', '.join(why)}); --beam-validity dolfyn keeps them"
    )


def bottom_velocity_instrument(r: PD0Reading, valid: np.ndarray) -> np.ndarray:
    """[J, 3] the bottom's velocity relative to the instrument, instrument frame (NaN without a solution)."""
    J = len(r)
    out = np.full((J, 3), np.nan)
    bt = r.bt_velocity_mps.astype(float)
    comp_ok = ~r.bt_velocity_bad[:, :3].any(axis=1) & r.has_bottom_track
    # beam: least squares over the valid beams with the beam unit vectors u_i (rows of inv(B2I)[:, :3])
    U = np.linalg.inv(r.beam_to_instrument())[:, :3]
    for j in np.flatnonzero((r.coord_sys == "beam") & (valid.sum(axis=1) >= 3)):
        m = valid[j]
        out[j] = np.linalg.lstsq(U[m], bt[j, m], rcond=None)[0]
    inst = (r.coord_sys == "inst") & comp_ok
    out[inst] = bt[inst, :3]
    earth = (r.coord_sys == "earth") & comp_ok
    if earth.any():
        A = attitude_matrix(r.heading_deg[earth], r.pitch_deg[earth], r.roll_deg[earth])
        out[earth] = np.einsum("jab,jb->ja", A, bt[earth, :3])
    ship = (r.coord_sys == "ship") & comp_ok
    if ship.any():  # ship = H(EA) P R instrument with tilts applied, H(EA) instrument without
        tilt = r.use_tilts[ship]
        A = attitude_matrix(
            r.heading_alignment_deg[ship], np.where(tilt, r.pitch_deg[ship], 0.0), np.where(tilt, r.roll_deg[ship], 0.0)
        )
        out[ship] = np.einsum("jab,jb->ja", A, bt[ship, :3])
    return out


def dvl_arrays(
    r: PD0Reading, inst_to_dvl=INST_TO_DVL_DOWN, mounting_rpy_deg=(0.0, 0.0, 0.0), validity: str = "auvsim"
) -> tuple[dict, list]:
    """The dataset's dvl arrays from a PD0 reading (module doc), and notes on what was done;
    validity: the per-beam rule (beam_validity)."""
    notes = []
    if not r.has_bottom_track.any():
        raise PD0Error(
            f"{r.path}: no bottom-track data in any of its {len(r)} ensembles "
            "(a water-profile-only file); auvsim needs the bottom track"
        )
    if (r.coord_sys == "ship").any():
        ship = r.coord_sys == "ship"
        how = (
            "pitch and roll applied (EX use tilts): undone with the tilt sensors"
            if r.use_tilts[ship].all()
            else ("without tilts" if not r.use_tilts[ship].any() else "with and without tilts")
        )
        notes.append(
            f"{int(ship.sum())} ensemble(s) in ship coordinates, {how}; heading alignment EA "
            f"{sorted(set(np.round(r.heading_alignment_deg[ship], 2).tolist()))} deg undone"
        )
    valid = beam_validity(r, validity)
    lost = _dropped_by_rule(r, valid) if validity != "dolfyn" else None
    if lost:
        notes.append(lost)
    v_dvl = -bottom_velocity_instrument(r, valid) @ np.asarray(inst_to_dvl, float).T
    lock = np.isfinite(v_dvl).all(axis=1)
    C_bd = frames.rpy_deg_to_rotmat(mounting_rpy_deg)
    v_body = v_dvl @ C_bd.T
    th = np.deg2rad(r.beam_angle_deg)
    rng = np.where(valid, r.bt_range_m / np.cos(th), np.nan)
    err = np.where(r.bt_velocity_bad[:, 3] | ~r.has_bottom_track, np.nan, r.bt_velocity_mps[:, 3].astype(float))
    out = {
        "time_s": r.time_s,
        "measured_at_s": r.time_s,
        "ensemble_number": r.number,
        "velocity_dvl_mps": v_dvl,
        "velocity_body_mps": v_body,
        "bottom_lock": lock.astype(np.uint8),
        "beam_valid": valid.astype(np.uint8),
        "beam_range_m": rng,
        "beam_vertical_range_m": r.bt_range_m,
        "error_velocity_mps": err,
        "correlation": r.bt_correlation,
        "percent_good": r.bt_percent_good,
        "instrument_heading_deg": r.heading_deg,
        "instrument_pitch_deg": r.pitch_deg,
        "instrument_roll_deg": r.roll_deg,
    }
    if (r.coord_sys == "beam").any():
        out["beam_velocity_mps"] = np.where(valid, -r.bt_velocity_mps.astype(float), np.nan)
    n_bad = int(r.bt_velocity_bad[r.has_bottom_track].sum())
    notes.append(
        f"{int(lock.sum())} of {len(r)} ensembles have a bottom-track velocity; "
        f"{n_bad} bad-value flags (-32.768 m/s) marked invalid"
    )
    moving = lock & (np.hypot(v_dvl[:, 0], v_dvl[:, 1]) > 0.3)
    if moving.sum() >= 10 and np.median(v_dvl[moving, 0]) < 0:
        notes.append(
            "warning: the median forward DVL velocity while moving is negative: is --inst-to-dvl right "
            "for how the instrument is mounted?"
        )
    return out, notes


def _trajectory_attrs(r: PD0Reading, notes: list, inst_to_dvl, mounting) -> dict:
    coords = sorted(set(r.coord_sys.tolist()))
    return {
        "pd0_file": r.path,
        "coord_sys": ",".join(coords),
        "time_source": r.time_source,
        "start_time_utc": r.start_time_utc,
        "serial_number": r.serial_number,
        "firmware": r.firmware,
        "beam_angle_deg": r.beam_angle_deg,
        "beam_pattern": r.beam_pattern,
        "orientation": r.orientation,
        "inst_to_dvl": json.dumps(np.asarray(inst_to_dvl, float).tolist()),
        "mounting_rpy_deg": json.dumps(list(map(float, mounting))),
        "notes": json.dumps(notes),
    }


def align_reference(dvl: dict, truth: dict, origin: str, r: PD0Reading) -> tuple[dict, dict, list]:
    """Truth on the PD0 time base; DVL pings outside the reference's span are dropped."""
    notes = []
    if origin == "unix":
        if not r.start_time_utc or r.time_source != "clock":
            raise RecordingError(
                f"{r.path}: the reference time is Unix time but the PD0 clock is unusable; "
                "give the reference time relative to the first ensemble (origin = 'relative')"
            )
        truth = dict(truth, time_s=truth["time_s"] - r.clock_unix_s[0])
    t, tr = dvl["time_s"], truth["time_s"]
    keep = (t >= tr[0]) & (t <= tr[-1])
    if keep.sum() < 3:
        raise RecordingError(
            f"{r.path}: the reference covers [{tr[0]:.1f}, {tr[-1]:.1f}] s on the PD0 time base, "
            f"which holds {int(keep.sum())} of its pings [{t[0]:.1f}, {t[-1]:.1f}] s: "
            "time bases not aligned?"
        )
    if not keep.all():
        notes.append(f"{int((~keep).sum())} ping(s) outside the reference's time span dropped")
    return {k: (v[keep] if np.ndim(v) and len(v) == len(t) else v) for k, v in dvl.items()}, truth, notes


def import_pd0(
    files,
    out,
    reference=None,
    mapping=None,
    inst_to_dvl=INST_TO_DVL_DOWN,
    mounting_rpy_deg=(0.0, 0.0, 0.0),
    train="",
    val="",
    test="",
    overwrite=False,
    fit_latency=True,
    force=False,
    validity="auvsim",
    ping_interval_s=None,
) -> dict:
    """Import PD0 files (one trajectory each, id = file stem) into a dataset; see the module doc.
    `reference`: one navigation CSV per file (or None); splits by 1-based file number as in
    `auvsim import csv` (none given: all train; otherwise only those listed)."""
    out = Path(out)
    check_output(out, overwrite)
    files = [Path(f) for f in files]
    if (reference is None) != (mapping is None):
        raise RecordingError(
            "--reference and --mapping go together (the mapping's [truth] section reads the reference CSV)"
        )
    refs = (
        [None] * len(files)
        if reference is None
        else [Path(x) for x in ([reference] if isinstance(reference, (str, Path)) else reference)]
    )
    if len(refs) != len(files):
        raise RecordingError(f"--reference: one navigation file per PD0 file ({len(files)} PD0, {len(refs)} given)")
    splits = select_splits(len(files), "file", train, val, test)
    m = load_mapping(mapping) if mapping is not None else None
    if m is not None and m["truth"] is None:
        raise MappingError(f"{m['path']}: no [truth] section to read the reference navigation with")
    trajs, attrs, report, split_of = {}, {}, {}, {}
    for k, (f, ref) in enumerate(zip(files, refs), start=1):
        if k not in splits:
            continue
        r = read_pd0(f, ping_interval_s)
        dvl, notes = dvl_arrays(r, inst_to_dvl, mounting_rpy_deg, validity)
        notes = r.notes + notes
        if m is not None:
            truth = truth_columns(read_columns(ref, m["truth"]["fields"], (), m["encoding"], m["delimiter"]))
            dvl, truth, more = align_reference(dvl, truth, m["truth"]["fields"]["time"]["origin"], r)
            notes += more
            try:
                groups = labelled_trajectory(dvl, truth, force)
            except RecordingError as exc:
                raise RecordingError(f"{f} with {ref}: {exc}") from None
        else:
            groups = {"dvl": dvl}
            notes.append("no reference navigation: the dataset holds DVL data only (no labels)")
        tid = f.stem
        if tid in trajs:
            raise RecordingError(f"two PD0 files named {tid!r}")
        trajs[tid] = groups
        split_of[tid] = splits[k]
        attrs[tid] = _trajectory_attrs(r, notes, inst_to_dvl, mounting_rpy_deg)
        report[tid] = {
            "ensembles": len(r),
            "bottom_lock": int(dvl["bottom_lock"].sum()),
            "time_source": r.time_source,
            "coord_sys": attrs[tid]["coord_sys"],
            "notes": notes,
        }
    labels = "none" if m is None else "vdot_b,a_inertial_b"
    write_dataset(
        out,
        trajs,
        split_of,
        {
            "name": "pd0",
            "vehicle": (m or {}).get("vehicle", "unknown"),
            "files": [str(f) for f in files],
            "reference": [str(x) for x in refs if x],
        },
        labels=labels,
        attrs=attrs,
        extra_docs=FIELD_DOCS,
        time_units={  # a valid ensemble clock: CF time units from the first ensemble
            tid: f"seconds since {a['start_time_utc']}" for tid, a in attrs.items() if a["time_source"] == "clock"
        },
    )
    summary = {"file": str(out), "labels": labels, "trajectories": report}
    if m is not None and fit_latency:
        from auvsim.calibration.dvl import CalibrationError, load_tracks
        from auvsim.calibration.dvl import fit_latency as fit

        try:
            tau, _ = fit(load_tracks(out))
            summary["fitted_latency_s"] = round(float(tau), 3)
        except CalibrationError as exc:
            summary["fitted_latency_s"] = None
            summary["latency_note"] = str(exc)
    return summary


def _matrix(text: str) -> np.ndarray:
    try:
        v = np.array([float(x) for x in text.replace(",", " ").split()])
    except ValueError:
        raise RecordingError(f"--inst-to-dvl {text!r}: nine numbers, row-major") from None
    if v.size != 9 or not np.isfinite(v).all():
        raise RecordingError(f"--inst-to-dvl {text!r}: nine finite numbers, row-major")
    A = v.reshape(3, 3)
    if not np.allclose(A @ A.T, np.eye(3), atol=1e-6) or np.linalg.det(A) < 0:
        raise RecordingError(f"--inst-to-dvl {text!r}: not a rotation (orthonormal with determinant +1)")
    return A


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim import pd0", description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+", help="PD0 files (one trajectory each)")
    ap.add_argument("--out", required=True)
    ap.add_argument(
        "--reference", nargs="+", help="reference navigation CSV (truth) per PD0 file, read with --mapping's [truth]"
    )
    ap.add_argument("--mapping", help="TOML mapping for the reference (auvsim.importers.mapping)")
    ap.add_argument(
        "--inst-to-dvl",
        default=None,
        help="instrument -> DVL frame rotation, 9 numbers row-major "
        "(default: 0 1 0  1 0 0  0 0 -1, beam 3 forward, down-looking)",
    )
    ap.add_argument(
        "--mounting-rpy-deg",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        help="DVL -> body FRD mounting, ZYX roll pitch yaw in degrees",
    )
    add_split_options(ap, "files")
    ap.add_argument(
        "--ping-interval-s",
        type=float,
        help="time the ensembles as ensemble number x this interval [s] (where the clock and the file's "
        "ping interval are unusable; default: the clock)",
    )
    ap.add_argument(
        "--beam-validity",
        choices=VALIDITY_RULES,
        default="auvsim",
        help="per-beam rule in beam coordinates: auvsim (range, correlation, percent good) or dolfyn "
        "(every value that is not the bad-value flag)",
    )
    args = ap.parse_args(argv)
    try:
        A = INST_TO_DVL_DOWN if args.inst_to_dvl is None else _matrix(args.inst_to_dvl)
        if not np.isfinite(args.mounting_rpy_deg).all():
            raise RecordingError(f"--mounting-rpy-deg {args.mounting_rpy_deg}: not finite")
        summary = import_pd0(
            args.files,
            args.out,
            args.reference,
            args.mapping,
            A,
            args.mounting_rpy_deg,
            args.train,
            args.val,
            args.test,
            args.overwrite,
            force=args.force,
            validity=args.beam_validity,
            ping_interval_s=args.ping_interval_s,
        )
    except (PD0Error, RecordingError, MappingError) as exc:
        return console.error("auvsim import pd0", exc)
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
