"""`auvsim import csv DIR|FILE... --mapping map.toml --out X.h5`: CSV logs into the dataset format.

Each recording is a folder (the mapping's `recordings` glob picks sub-folders of
a directory given; otherwise the directory itself is one recording) whose files
match the mapping's [dvl] and [truth] `file` globs, or one CSV file that holds
every mapped column. Columns are converted to SI with the units the mapping
declares (auvsim.importers.mapping) and checked for plausibility
(auvsim.importers.recording.check_plausible). A DVL row whose velocity is NaN or blank, or
whose `valid` column is 0, is a dropout: bottom lock 0 and velocity NaN, kept
as data. Truth rows must be complete. Without a [truth] section the dataset
holds DVL data only (root attribute labels = "none"), and tools that need
labels refuse it by name.
"""

from __future__ import annotations

import csv
import datetime
import json
import math
import re
import sys
from pathlib import Path

import numpy as np

from auvsim import console, frames
from auvsim.data.errors import ConfigError
from auvsim.data.plan import check_output_path
from auvsim.importers.mapping import MappingError, load_mapping
from auvsim.importers.recording import (
    RecordingError,
    add_split_options,
    build_trajectory,
    import_summary,
    parse_ranges,
    write_dataset,
)


def _natural(s: str):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", s)]


def _cell(text: str, iso: bool) -> float:
    """One cell as a float: blank or nan -> NaN; an ISO-8601 stamp (iso) -> POSIX seconds, UTC if no zone."""
    text = text.strip()
    if not text:
        return math.nan
    if iso:
        t = datetime.datetime.fromisoformat(text.replace("Z", "+00:00"))
        return (t if t.tzinfo else t.replace(tzinfo=datetime.timezone.utc)).timestamp()
    return float(text)


def read_columns(path: Path, fields: dict, allow_nan=(), encoding: str = "utf-8", delimiter: str = ",") -> dict:
    """Mapped columns of a CSV file with a header row, in SI units ({name: float array}), read with the
    csv module (quoting, the mapping's delimiter and encoding). A blank or nan cell is NaN, refused
    except in the fields named in allow_nan; text that is not a number is refused naming its cell."""
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path}: no such file")
    try:
        with open(path, newline="", encoding=encoding) as fh:
            rows = list(csv.reader(fh, delimiter=delimiter))
    except UnicodeDecodeError as exc:
        raise RecordingError(
            f"{path}: not {encoding} text ({exc.reason} at byte {exc.start}); declare the file's encoding in the "
            'mapping (e.g. encoding = "latin-1")'
        ) from None
    except csv.Error as exc:
        raise RecordingError(f"{path}: not readable as CSV ({exc})") from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise RecordingError(f"{path}: empty file (no header row)")
    header = [h.strip() for h in rows[0]]
    missing = [f["column"] for f in fields.values() if f["column"] not in header]
    if missing:
        raise RecordingError(f"{path}: missing column(s) {missing} (the file has {header})")
    body = rows[1:]
    if not body:
        raise RecordingError(f"{path}: a header but no data rows")
    wrong = next((i for i, r in enumerate(body) if len(r) != len(header)), None)
    if wrong is not None:
        raise RecordingError(
            f"{path}: data row {wrong + 1} has {len(body[wrong])} values, the header names {len(header)} columns"
        )
    out = {}
    for name, f in fields.items():
        col, iso = header.index(f["column"]), f["unit"] == "iso8601"
        v = np.empty(len(body))
        for i, r in enumerate(body):
            try:
                v[i] = _cell(r[col], iso)
            except ValueError:
                what = "an ISO-8601 time stamp" if iso else "a number"
                raise RecordingError(
                    f"{path}: column {f['column']!r}, data row {i + 1}: {r[col].strip()!r} is not {what}"
                ) from None
        v *= f["scale"]
        bad = np.flatnonzero(np.isinf(v) | (np.isnan(v) & (name not in allow_nan)))
        if len(bad):
            raise RecordingError(
                f"{path}: column {f['column']!r} has NaN/inf/blank at data row(s) {(bad + 1).tolist()[:10]}"
            )
        out[name] = v
    t = out["time"]
    back = np.flatnonzero(np.diff(t) <= 0)
    if len(back):
        raise RecordingError(f"{path}: time stamps not strictly increasing at data row(s) {(back + 2).tolist()[:10]}")
    return out


def dvl_record(cols: dict, frame: str, mounting_rpy_deg) -> dict:
    """DVL arrays from mapped columns: velocity_dvl/body [J, 3] (NaN in dropouts), bottom_lock [J]."""
    v = np.column_stack([cols["vx"], cols["vy"], cols["vz"]])
    lock = np.isfinite(v).all(axis=1)
    if "valid" in cols:
        lock &= np.nan_to_num(cols["valid"]) != 0
    v[~lock] = np.nan
    v_body = (
        frames.apply(np.broadcast_to(frames.rpy_deg_to_rotmat(mounting_rpy_deg), (len(v), 3, 3)), v)
        if frame == "dvl"
        else v
    )
    return {
        "time_s": cols["time"],
        "velocity_dvl_mps": v,
        "velocity_body_mps": v_body,
        "bottom_lock": lock.astype(np.uint8),
    }


def truth_columns(cols: dict) -> dict:
    """Truth columns renamed to what auvsim.importers.recording.build_trajectory reads (angles already in rad)."""
    return {("time_s" if k == "time" else k): v for k, v in cols.items()}


def check_output(out: Path, overwrite: bool) -> None:
    """The generator's output-path checks (directory, under a file, not writable), as RecordingError."""
    try:
        check_output_path(out, overwrite)
    except ConfigError as exc:
        raise RecordingError(str(exc)) from None


def select_splits(count: int, what: str, train: str = "", val: str = "", test: str = "") -> dict:
    """{1-based number: split} from --train/--val/--test ranges over `count` recordings (named `what`
    in errors): with none given all go to train; otherwise only those listed are imported."""
    splits = {}
    for name, spec in (("val", val), ("test", test), ("train", train)):
        for k in parse_ranges(spec):
            if k > count:
                raise RecordingError(f"--{name} {spec}: {what} {k} does not exist ({count} found)")
            if k in splits:
                raise RecordingError(f"{what} {k} is in two splits")
            splits[k] = name
    return splits or {k: "train" for k in range(1, count + 1)}


def labelled_trajectory(dvl: dict, truth: dict, force: bool = False) -> dict:
    """A trajectory with truth and labels at the DVL stamps (recording.build_trajectory), dropouts kept;
    force: implausible units warned about instead of refused."""
    lock = dvl["bottom_lock"].astype(bool)
    v = dvl["velocity_body_mps"]
    proxy = {"time_s": dvl["time_s"], "vx": v[:, 0], "vy": v[:, 1], "vz": v[:, 2]}
    tr = build_trajectory(proxy, truth, "rad", force)
    tr["dvl"].update(velocity_dvl_mps=dvl["velocity_dvl_mps"], velocity_body_mps=v, bottom_lock=lock.astype(np.uint8))
    for k, val in dvl.items():
        tr["dvl"].setdefault(k, val)
    return tr


def find_recordings(paths: list, mapping: dict) -> list[tuple[str, dict]]:
    """[(id, {"dvl": file, "truth": file})] for the paths given (see the module doc)."""
    recs = []
    for p in map(Path, paths):
        if p.is_file():
            recs.append((p.stem, {s: p for s in ("dvl", "truth") if mapping[s]}))
            continue
        if not p.is_dir():
            raise RecordingError(f"{p}: no such file or directory")
        folders = (
            sorted((d for d in p.glob(mapping["recordings"]) if d.is_dir()), key=lambda d: _natural(d.name))
            if mapping["recordings"]
            else [p]
        )
        if not folders:
            raise RecordingError(f"{p}: no sub-folder matches recordings = {mapping['recordings']!r}")
        for d in folders:
            files = {}
            for s in ("dvl", "truth"):
                if not mapping[s]:
                    continue
                pat = mapping[s]["file"]
                if not pat:
                    raise RecordingError(f"{d}: the mapping's [{s}] has no `file` glob; pass the CSV file itself")
                hits = sorted(d.glob(pat))
                if len(hits) != 1:
                    raise RecordingError(f"{d}: [{s}] file = {pat!r} matches {len(hits)} files (needs exactly one)")
                files[s] = hits[0]
            recs.append((d.name, files))
    ids = [r[0] for r in recs]
    if len(set(ids)) != len(ids):
        raise RecordingError(f"recording names repeat: {ids}")
    return recs


def import_recording(files: dict, mapping: dict, force: bool = False) -> dict:
    """One recording's groups: {"dvl": ...} or {"truth": ..., "dvl": ...}."""
    dvl = None
    if mapping["dvl"]:
        cols = read_columns(
            files["dvl"],
            mapping["dvl"]["fields"],
            ("vx", "vy", "vz", "valid"),
            mapping["encoding"],
            mapping["delimiter"],
        )
        dvl = dvl_record(cols, mapping["dvl"]["frame"], mapping["mounting_rpy_deg"])
    if not mapping["truth"]:
        return {"dvl": dvl}
    truth = truth_columns(
        read_columns(
            files["truth"],
            mapping["truth"]["fields"],
            (),
            mapping["encoding"],
            mapping["delimiter"],
        )
    )
    if dvl is None:
        raise RecordingError(f"{mapping['path']}: a [truth] section without [dvl]: nothing to estimate from")
    return labelled_trajectory(dvl, truth, force)


def import_csv_recordings(
    paths, mapping_path, out, train="", val="", test="", overwrite=False, ids=None, source=None, force=False
) -> dict:
    """Import recordings through a mapping into one dataset file. Splits by 1-based recording
    number in (natural) name order: with none given every recording is imported as train;
    otherwise only those listed. `ids(k, name)`, when given, names trajectory k."""
    out = Path(out)
    check_output(out, overwrite)
    mapping = load_mapping(mapping_path)
    if mapping["dvl"] is None:
        raise RecordingError(f"{mapping['path']}: no [dvl] section: nothing to import")
    recs = find_recordings(paths, mapping)
    splits = select_splits(len(recs), "recording", train, val, test)
    trajs, split_of = {}, {}
    for k, (rid, files) in enumerate(recs, start=1):
        if k not in splits:
            continue
        tid = ids(k, rid) if ids else rid
        try:
            trajs[tid] = import_recording(files, mapping, force)
        except RecordingError as exc:
            raise RecordingError(f"{rid}: {exc}") from None
        split_of[tid] = splits[k]
    labels = "none" if mapping["truth"] is None else "vdot_b,a_inertial_b"
    write_dataset(
        out,
        trajs,
        split_of,
        source
        or {
            "name": "csv",
            "vehicle": mapping["vehicle"],
            "mapping": mapping["path"],
            "inputs": [str(p) for p in paths],
        },
        labels=labels,
    )
    return import_summary(out, trajs, split_of, labels)


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim import csv", description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="+", help="recording folders (or a directory of them) or CSV files")
    ap.add_argument("--mapping", required=True, help="TOML mapping file, or a shipped one by name (snapir_akit)")
    ap.add_argument("--out", required=True)
    add_split_options(ap, "recordings")
    args = ap.parse_args(argv)
    try:
        summary = import_csv_recordings(
            args.paths, args.mapping, args.out, args.train, args.val, args.test, args.overwrite, force=args.force
        )
    except (RecordingError, MappingError) as exc:
        return console.error("auvsim import csv", exc)
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
