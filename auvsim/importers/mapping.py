"""Column mappings for CSV recordings: which column holds what, in which unit and frame (TOML).

    [dvl]                      # DVL velocity (required for `auvsim import csv`)
    file = "DVL*.csv"          # glob inside each recording folder (omit: the file given)
    frame = "body"             # "body" (FRD) or "dvl" (rotated with mounting_rpy_deg)
    time = ["t_ms", "ms"]      # [column, unit], or {column = "t_ms", unit = "ms"}
    vx = ["u", "mm/s"]         # vy, vz alike
    valid = ["lock", "1"]      # optional: 0 marks a dropout (bottom lock false)

    [truth]                    # reference navigation (optional; without it: DVL data only)
    time = ["t", "s"]          # origin = "unix" in the table form: absolute Unix seconds
    lat, lon = [.., "deg"]; alt = [.., "m"]   (or north, east, down in m)
    vn, ve, vd = [.., "m/s"]; roll, pitch, yaw = [.., "deg"]

Top level: `vehicle` (name recorded in the dataset), `recordings` (glob of the
sub-folders of a directory, one recording each), `mounting_rpy_deg` (DVL
frame to body FRD, ZYX, deg; used when dvl.frame = "dvl"), `encoding` of the
CSV files (default "utf-8"; e.g. "latin-1") and their `delimiter` (default ",";
quoted cells are read as the csv module does).
Units convert to SI on import: time s, ms, us, or "iso8601" (time stamps such as
2026-06-08T10:00:00.5Z, read as seconds; a stamp without a zone is taken as UTC);
velocity m/s, cm/s, mm/s, knots; angles rad, deg; lengths m, cm, mm.
"""

from __future__ import annotations

import codecs
import math
from pathlib import Path

from auvsim import tomlio
from auvsim.checks import check_kinds

UNITS = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "iso8601": 1.0},
    "velocity": {"m/s": 1.0, "cm/s": 1e-2, "mm/s": 1e-3, "knots": 1852.0 / 3600.0},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "flag": {"1": 1.0},
}
FIELDS = {
    "dvl": {"time": "time", "vx": "velocity", "vy": "velocity", "vz": "velocity", "valid": "flag"},
    "truth": {
        "time": "time",
        "lat": "angle",
        "lon": "angle",
        "alt": "length",
        "north": "length",
        "east": "length",
        "down": "length",
        "vn": "velocity",
        "ve": "velocity",
        "vd": "velocity",
        "roll": "angle",
        "pitch": "angle",
        "yaw": "angle",
    },
}
REQUIRED = {"dvl": ("time", "vx", "vy", "vz"), "truth": ("time", "vn", "ve", "vd", "roll", "pitch", "yaw")}
SHIPPED = Path(__file__).parent / "mappings"


class MappingError(ValueError):
    """A mapping that cannot be used; the message names the file and the field."""


def _column(where: str, spec) -> dict:
    if isinstance(spec, list) and len(spec) == 2 and all(isinstance(s, str) for s in spec):
        return {"column": spec[0], "unit": spec[1], "origin": "relative"}
    if isinstance(spec, dict) and isinstance(spec.get("column"), str) and isinstance(spec.get("unit"), str):
        extra = set(spec) - {"column", "unit", "origin"}
        if extra:
            raise MappingError(f"{where}: unknown key(s) {sorted(extra)} (column, unit, origin)")
        origin = spec.get("origin", "relative")
        if origin not in ("relative", "unix"):
            raise MappingError(f"{where}.origin: {origin!r} is not 'relative' or 'unix'")
        return {"column": spec["column"], "unit": spec["unit"], "origin": origin}
    raise MappingError(f"{where}: give [column, unit] or {{column = ..., unit = ...}}, got {spec!r}")


def load_mapping(path) -> dict:
    """A validated mapping: {"vehicle", "recordings", "mounting_rpy_deg", "dvl": {...}, "truth": {...} | None};
    each field as {"column", "unit", "scale" (to SI), "origin"}."""
    path = Path(path)
    if not path.is_file() and (SHIPPED / f"{path}.toml").is_file():
        path = SHIPPED / f"{path}.toml"
    shipped = sorted(p.stem for p in SHIPPED.glob("*.toml"))
    raw = tomlio.read(path, "--mapping", MappingError, f" (shipped mappings: {shipped})")
    unknown = set(raw) - {"vehicle", "recordings", "mounting_rpy_deg", "dvl", "truth", "encoding", "delimiter"}
    if unknown:
        raise MappingError(f"{path}: unknown top-level key(s) {sorted(unknown)}")
    check_kinds(
        raw,
        {
            "vehicle": "str",
            "recordings": "str",
            "encoding": "str",
            "delimiter": "str",
            "dvl": "table",
            "truth": "table",
        },
        str(path),
        MappingError,
    )
    out = {
        "path": str(path),
        "vehicle": str(raw.get("vehicle", "unknown")),
        "recordings": raw.get("recordings"),
        "mounting_rpy_deg": raw.get("mounting_rpy_deg", [0.0, 0.0, 0.0]),
        "encoding": raw.get("encoding", "utf-8"),
        "delimiter": raw.get("delimiter", ","),
    }
    try:
        codecs.lookup(out["encoding"])
    except LookupError:
        raise MappingError(f"{path}: encoding {out['encoding']!r} is not a known text encoding") from None
    if len(out["delimiter"]) != 1 or out["delimiter"] in '"\r\n':
        raise MappingError(
            f"{path}: delimiter must be one character (not a quote or newline), got {out['delimiter']!r}"
        )
    m = out["mounting_rpy_deg"]
    if not (isinstance(m, list) and len(m) == 3 and all(isinstance(x, (int, float)) and math.isfinite(x) for x in m)):
        raise MappingError(f"{path}: mounting_rpy_deg must be three finite numbers, got {m!r}")
    for section in ("dvl", "truth"):
        sec = raw.get(section)
        if sec is None:
            out[section] = None
            continue
        if not isinstance(sec, dict):
            raise MappingError(f"{path}: [{section}] must be a table")
        fields, meta = {}, {"file": sec.get("file"), "frame": sec.get("frame", "body")}
        if section == "dvl" and meta["frame"] not in ("body", "dvl"):
            raise MappingError(f"{path}: dvl.frame {meta['frame']!r} is not 'body' or 'dvl'")
        for key, spec in sec.items():
            if key in ("file", "frame"):
                if not isinstance(spec, str):
                    raise MappingError(f"{path}: {section}.{key}: expected a string, got {spec!r}")
                continue
            if key not in FIELDS[section]:
                raise MappingError(f"{path}: {section}.{key} is not a field (one of {sorted(FIELDS[section])})")
            f = _column(f"{path}: {section}.{key}", spec)
            kind = FIELDS[section][key]
            if f["unit"] not in UNITS[kind]:
                raise MappingError(
                    f"{path}: {section}.{key}: unknown unit {f['unit']!r} for a {kind} "
                    f"(one of {', '.join(UNITS[kind])})"
                )
            if f["unit"] == "iso8601" and key != "time":
                raise MappingError(f"{path}: {section}.{key}: iso8601 is a unit of the time column only")
            f["scale"] = UNITS[kind][f["unit"]]
            fields[key] = f
        missing = [k for k in REQUIRED[section] if k not in fields]
        if section == "truth" and not (
            {"lat", "lon", "alt"} <= set(fields) or {"north", "east", "down"} <= set(fields)
        ):
            missing.append("lat/lon/alt or north/east/down")
        if missing:
            raise MappingError(f"{path}: [{section}] lacks {missing}")
        out[section] = {"fields": fields, **meta}
    if out["dvl"] is None and out["truth"] is None:
        raise MappingError(f"{path}: neither a [dvl] nor a [truth] section")
    return out
