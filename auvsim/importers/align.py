"""A recording with its DVL timing corrected: `auvsim align --data X.h5 --calibration CAL.json --out Y.h5`.

A DVL whose stamps lead or lag its reference navigation by τ (the calibration's
signed latency: stamp = measurement time + τ, auvsim.calibration.dvl) makes any
score of an acceleration estimator depend on that timing. Aligning removes it:
each trajectory's DVL readings are moved to the instants they measured,
m = stamp − τ, and read back on the trajectory's own DVL stamps by linear
interpolation between the two readings around each stamp (exactly the reading
when τ is a whole number of ping intervals). So the DVL time base is kept, and
the labels, which are the reference's at those stamps, stay valid unchanged
(as does the truth group). Validity flags (bottom_lock, beam_valid) need both readings valid;
stamps with no reading on both sides (the first or last |τ| seconds) become
invalid (NaN velocity, no bottom lock). measured_at_s becomes the stamp.
Interpolating between two pings averages their noise: at half-interval shifts
the white-noise standard deviation drops to about 0.71 of the recorded one.

τ per trajectory comes from the calibration's `per_trajectory` entries (each
fitted on that trajectory alone); a trajectory without its own determined entry
takes the pooled value, with a warning. The calibration must be of this data: each
entry's DVL fingerprint is compared with the trajectory's. The lever-arm term is
not corrected (latency only). The raw file is not touched; the copy records the
shift and the calibration's source in its attributes (root `alignment`, per
trajectory `dvl_latency_corrected_s`). Works on every dataset with a dvl group
(Snapir, CSV, PD0 with or without a reference, generated); a generated dataset can
also be aligned by its known latencies (time_s − measured_at_s, `--known-latency`).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
from pathlib import Path

import h5py
import numpy as np

from auvsim import console
from auvsim.calibration.dvl import dvl_fingerprint
from auvsim.data.reader import DatasetError, open_dataset

LOG = console.logger("align")

#: dvl fields that are not readings of the DVL (the stamps, the reference's labels at the stamps)
NOT_READINGS = {"time_s", "measured_at_s", "vdot_b_mps2", "a_inertial_b_mps2", "v_b_mps", "ensemble_number"}
#: dvl fields that are validity flags (valid after the shift only if both readings were)
FLAGS = {"bottom_lock", "beam_valid"}


class AlignError(ValueError):
    """A calibration that does not fit the data, or data that cannot be aligned; the message names it."""


def protocol(ds) -> str:
    """The scoring protocol a dataset stands for (ds: reader.Dataset): "aligned" for a copy written
    by align_dataset (root attribute `alignment`), "as recorded" otherwise."""
    return "aligned" if "alignment" in ds.file.attrs else "as recorded"


def shift_readings(t_s: np.ndarray, latency_s: float, arrays: dict) -> dict:
    """The DVL readings of one trajectory, moved from their stamps t_s [J] (s) to the instants they
    measured (t_s − latency_s) and read back at t_s (module doc). arrays {name: [J, ...]}: readings
    and flags; returns the same keys, invalid where no reading lies on both sides."""
    t_s = np.asarray(t_s, float)
    m = t_s - latency_s
    k = np.searchsorted(m, t_s, side="right") - 1  # m[k] <= t < m[k + 1]
    inside = (k >= 0) & ((k < len(m) - 1) | np.isclose(t_s, m[-1], rtol=0, atol=1e-9))
    k = np.clip(k, 0, len(m) - 2)
    w = np.clip((t_s - m[k]) / (m[k + 1] - m[k]), 0.0, 1.0)
    at_lo, at_hi = np.isclose(w, 0.0, atol=1e-9), np.isclose(w, 1.0, atol=1e-9)
    done = {}
    for name, a in arrays.items():
        a = np.asarray(a)
        shape = (len(t_s),) + (1,) * (a.ndim - 1)
        lo, hi = a[k], a[np.minimum(k + 1, len(a) - 1)]
        lo_only, hi_only = at_lo.reshape(shape), at_hi.reshape(shape)
        if name in FLAGS or a.dtype == bool:
            both = ((lo != 0) | hi_only) & ((hi != 0) | lo_only)
            done[name] = (both & inside.reshape(shape)).astype(a.dtype)
        elif np.issubdtype(a.dtype, np.floating):
            ww = w.reshape(shape)
            with np.errstate(invalid="ignore"):
                v = np.where(lo_only, lo, np.where(hi_only, hi, (1 - ww) * lo + ww * hi))
            done[name] = np.where(inside.reshape(shape), v, np.nan)
        else:  # counts and other integers: the nearer reading
            done[name] = np.where((w <= 0.5).reshape(shape), lo, hi)
    if "bottom_lock" in done:  # no lock, no velocity
        lock = done["bottom_lock"].astype(bool)
        for name in ("velocity_body_mps", "velocity_dvl_mps"):
            if name in done:
                done[name] = np.where(lock[:, None], done[name], np.nan)
    return done


def latencies_from_calibration(ds, cal: dict, tids: list[str], cal_name: str) -> tuple[dict, dict]:
    """({tid: τ}, {tid: 'per_trajectory' | 'pooled'}) for the trajectories tids, checked against the data."""
    if not isinstance(cal, dict) or "latency_s" not in cal or not isinstance(cal.get("per_trajectory"), list):
        raise AlignError(f"{cal_name}: not a calibration.json of `auvsim calibrate` (no latency_s / per_trajectory)")
    entries = {p.get("trajectory"): p for p in cal["per_trajectory"] if isinstance(p, dict)}
    if not set(entries) & set(tids):
        raise AlignError(
            f"{cal_name}: a calibration of another dataset: it names trajectories {sorted(entries)[:5]}, "
            f"none of {ds.path}'s {tids[:5]}"
        )
    pooled = (cal.get("latency_s") or {}).get("value")
    out, how = {}, {}
    for tid in tids:
        p = entries.get(tid)
        if p is not None and "dvl_fingerprint" in p:
            have = dvl_fingerprint(ds.load(tid, groups=("dvl",))["dvl"])
            if have != p["dvl_fingerprint"]:
                raise AlignError(
                    f"{cal_name}: trajectory {tid} was calibrated on other DVL data (fingerprint "
                    f"{p['dvl_fingerprint']}, {ds.path} has {have}): a calibration of another dataset"
                )
        value = None if p is None else (p.get("latency_s") or {}).get("value")
        if value is not None:
            out[tid], how[tid] = float(value), "per_trajectory"
            continue
        if pooled is None:
            raise AlignError(f"{cal_name}: trajectory {tid} has no determined latency and the pooled one is null")
        LOG.warning(
            f"trajectory {tid}: {'no entry' if p is None else 'latency not determined'} in {cal_name}; "
            f"takes the pooled latency {pooled:.3f} s"
        )
        out[tid], how[tid] = float(pooled), "pooled"
    return out, how


def known_latencies(ds, tids: list[str]) -> dict:
    """{tid: τ} of a generated dataset from its own record (time_s − measured_at_s, one value each)."""
    out = {}
    for tid in tids:
        d = ds.load(tid, groups=("dvl",))["dvl"]
        lag = np.asarray(d["time_s"], float) - np.asarray(d["measured_at_s"], float)
        if len(lag) == 0 or np.ptp(lag) > 1e-9:
            raise AlignError(f"{ds.path}: trajectory {tid} has no single latency in time_s − measured_at_s")
        out[tid] = float(np.median(lag))
    return out


def _sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def align_dataset(data, out, calibration=None, known_latency: bool = False, overwrite: bool = False) -> dict:
    """Write an aligned copy of `data` to `out` (module doc): latencies from `calibration` (a path to
    calibration.json or its dict) or, with known_latency, from a generated file's own record (s).
    Returns a summary."""
    data, out = Path(data), Path(out)
    if (calibration is None) == (not known_latency):
        raise AlignError("give either a calibration (--calibration CAL.json) or --known-latency")
    if out.exists() and not overwrite:
        raise AlignError(f"{out} exists (use --overwrite to replace it)")
    if out.resolve() == data.resolve():
        raise AlignError(f"{out}: the output would replace the input; the raw file is kept untouched")
    cal_name, cal_sha = "known latency (time_s − measured_at_s)", None
    if isinstance(calibration, dict):
        cal_name = f"calibration of {calibration.get('data', 'an unnamed dataset')}"
    elif calibration is not None:
        cal_name = str(calibration)
        try:
            text = Path(calibration).read_text()
            cal_sha = hashlib.sha256(text.encode()).hexdigest()
            calibration = json.loads(text)
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise AlignError(f"{cal_name}: not a readable calibration.json ({type(exc).__name__}: {exc})") from None
    with open_dataset(data) as ds:
        if "alignment" in ds.file.attrs:
            raise AlignError(f"{data}: already aligned ({ds.file.attrs['alignment']}); align the raw recording")
        tids = ds.trajectories()
        for tid in tids:
            if "dvl" not in ds.file[f"trajectories/{tid}"]:
                raise AlignError(f"{data}: trajectory {tid} has no dvl group")
        if known_latency:
            lat, how = known_latencies(ds, tids), dict.fromkeys(tids, "known")
        else:
            lat, how = latencies_from_calibration(ds, calibration, tids, cal_name)
    tmp = out.with_name(out.name + ".partial")
    out.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(data, tmp)
    try:
        with h5py.File(tmp, "r+") as f:
            for tid in tids:
                g = f[f"trajectories/{tid}/dvl"]
                t = g["time_s"][()]
                names = [k for k in g if k not in NOT_READINGS and g[k].shape[:1] == t.shape]
                shifted = shift_readings(t, lat[tid], {k: g[k][()] for k in names})
                for k, v in shifted.items():
                    g[k][...] = v
                if "measured_at_s" in g:
                    g["measured_at_s"][...] = t
                tg = f[f"trajectories/{tid}"]
                tg.attrs["dvl_latency_corrected_s"] = lat[tid]
                tg.attrs["dvl_latency_source"] = how[tid]
            record = {
                "source": str(data),
                "source_sha256": _sha256(data),
                "calibration": cal_name,
                "calibration_sha256": cal_sha,
                "latency_s": lat,
                "latency_from": how,
                "method": "readings moved to stamp − latency, linearly interpolated back to the stamps; "
                "lever arm not corrected",
            }
            f.attrs["alignment"] = json.dumps(record, sort_keys=True)
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return {"file": str(out), "trajectories": len(tids), "latency_s": lat, "latency_from": how}


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim align", description=__doc__.splitlines()[0].partition(": ")[0])
    ap.add_argument("--data", required=True, help="the recording (an auvsim dataset with a dvl group)")
    ap.add_argument("--calibration", help="calibration.json of `auvsim calibrate --data` on the same file")
    ap.add_argument(
        "--known-latency",
        action="store_true",
        help="a generated dataset: use its own latencies (time_s − measured_at_s) instead of a calibration",
    )
    ap.add_argument("--out", required=True, help="the aligned copy (.h5)")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    args = ap.parse_args(argv)
    try:
        res = align_dataset(args.data, args.out, args.calibration, args.known_latency, args.overwrite)
    except (AlignError, DatasetError, OSError) as exc:
        return console.error("auvsim align", exc)
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
