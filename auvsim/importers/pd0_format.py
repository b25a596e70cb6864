"""Read Teledyne RDI PD0 binary files (DVL/ADCP ensembles): the bottom track and what it needs.

    r = read_pd0("dive.000")
    r.bt_velocity_mps   # [J, 4] as stored: the bottom relative to the instrument, file coordinates
    r.notes             # what the reader skipped or assumed, in words

Layout (Teledyne RDI "WorkHorse Commands and
Output Data Format"): little-endian ensembles, each `7F 7F`, uint16 length
without the 2-byte checksum, byte 5 the number of data types, then uint16
offsets of the data types from the ensemble start. The checksum is the sum of
the ensemble's bytes modulo 65536. This reader uses the fixed leader (ID
0x0000), the variable leader (0x0080) and the bottom track (0x0600); other
data types (profiles, VMDAS navigation) are skipped.

Robustness, because real vehicle files are messier than examples:
- every ensemble whose checksum holds is kept; bytes that are not one (a
  partial last ensemble, garbage between ensembles) are skipped and counted;
- a change of configuration mid-file (fixed leader) is recorded per ensemble
  (`coord_sys` per ensemble) and noted;
- the ensemble clock (variable leader, the Y2K clock where present, else the
  two-digit-year clock) is used when it gives valid, non-decreasing dates;
  otherwise time is taken from the ensemble numbers and the ping interval
  (time per ping × pings per ensemble) and the note says so.

Units on output: m/s, m, degrees, seconds. Bad values are kept as read
(−32.768 m/s, as dolfyn keeps them) in `bt_velocity_mps`; `bt_velocity_bad`
marks them, and the importer (auvsim.importers.pd0) turns them into
invalid beams, never into velocities.
"""

from __future__ import annotations

import dataclasses
import datetime
from pathlib import Path

import numpy as np

HEADER_ID = 0x7F7F
FIXED_LEADER = (0x0000, 0x0001)
VARIABLE_LEADER = 0x0080
BOTTOM_TRACK = 0x0600
BAD_VELOCITY = -32768
COORD_SYSTEMS = ("beam", "inst", "ship", "earth")


class PD0Error(ValueError):
    """A file that cannot be read as PD0; the message names the file and the reason."""


@dataclasses.dataclass
class PD0Reading:
    """The ensembles of one PD0 file (J good ensembles). Frames: `coord_sys` per ensemble
    (beam: beams 1-4; inst: X, Y, Z, error; ship: starboard, forward, up, error;
    earth: east, north, up, error), as the instrument wrote them."""

    path: str
    number: np.ndarray  # [J] ensemble number (with its roll-over byte)
    time_s: np.ndarray  # [J] seconds from the first ensemble
    time_source: str  # "clock", "ensemble_number" (the file's ping interval) or "ping_interval" (the user's)
    start_time_utc: str  # ISO time of the first ensemble ('' when the clock is unusable)
    clock_unix_s: np.ndarray  # [J] the ensemble clock as Unix time (NaN where not a valid date)
    coord_sys: np.ndarray  # [J] one of COORD_SYSTEMS
    use_tilts: np.ndarray  # [J] bool: the EX command's "use tilts" (pitch and roll applied to ship/earth)
    heading_alignment_deg: np.ndarray  # [J] EA: the instrument's heading alignment to the ship/vehicle
    has_bottom_track: np.ndarray  # [J] bool: the ensemble holds a bottom-track data type
    bt_velocity_mps: np.ndarray  # [J, 4] bottom relative to the instrument, file coordinates, as read
    bt_velocity_bad: np.ndarray  # [J, 4] bool: the bad-value flag (-32768 mm/s)
    bt_range_m: np.ndarray  # [J, 4] vertical range to the bottom per beam (0 = no detection)
    bt_correlation: np.ndarray  # [J, 4] correlation magnitude, counts
    bt_amplitude: np.ndarray  # [J, 4] evaluation amplitude, counts
    bt_percent_good: np.ndarray  # [J, 4] percent good
    bt_corr_min: np.ndarray  # [J] the bottom-track correlation threshold
    heading_deg: np.ndarray  # [J]
    pitch_deg: np.ndarray  # [J]
    roll_deg: np.ndarray  # [J]
    ping_interval_s: float  # time per ping x pings per ensemble (first configuration)
    beam_angle_deg: float
    beam_pattern: str  # "convex" or "concave"
    orientation: str  # "down" or "up"
    n_beams: int
    serial_number: int
    firmware: str
    n_skipped_bytes: int  # bytes outside good ensembles
    n_bad_checksum: int  # candidate ensembles whose checksum failed
    notes: list

    def __len__(self):
        return len(self.number)

    def beam_to_instrument(self) -> np.ndarray:
        return beam_to_instrument(self.beam_angle_deg, self.beam_pattern)


def beam_to_instrument(beam_angle_deg: float, pattern: str = "convex") -> np.ndarray:
    """The 4x4 matrix from beam to instrument coordinates (X, Y, Z, error) for a Janus head
    (RDI's transformation: a = 1/(2 sin θ), b = 1/(4 cos θ), d = a/√2, c = +1 convex, −1 concave)."""
    th = np.deg2rad(beam_angle_deg)
    c = 1.0 if pattern == "convex" else -1.0
    a, b = 1 / (2 * np.sin(th)), 1 / (4 * np.cos(th))
    d = a / np.sqrt(2)
    return np.array([[c * a, -c * a, 0, 0], [0, 0, -c * a, c * a], [b, b, b, b], [d, d, -d, -d]])


def _u16(buf, i):
    return buf[i] | (buf[i + 1] << 8)


def _i16(buf, i):
    v = _u16(buf, i)
    return v - 65536 if v >= 32768 else v


def _clock(buf, vl, has_y2k):
    """Unix time of the variable leader's clock, or NaN when it is not a valid date."""
    try:
        if has_y2k:
            y = buf[vl + 57] * 100 + buf[vl + 58]
            mo, d, h, mi, s, hs = (buf[vl + k] for k in range(59, 65))
        else:
            yy = buf[vl + 4]
            y = 2000 + yy if yy < 80 else 1900 + yy
            mo, d, h, mi, s, hs = (buf[vl + k] for k in range(5, 11))
        t = datetime.datetime(y, mo, d, h, mi, s, hs * 10000, tzinfo=datetime.timezone.utc)
    except ValueError:
        return np.nan
    return t.timestamp()


def _fixed(buf, fl):
    """The fixed-leader fields this reader uses, as a comparable tuple."""
    cfg = _u16(buf, fl + 4)
    tpp = buf[fl + 22] * 60 + buf[fl + 23] + buf[fl + 24] / 100
    return {
        "coord": COORD_SYSTEMS[(buf[fl + 25] >> 3) & 3],
        "tilts": bool((buf[fl + 25] >> 2) & 1),  # EX: pitch and roll applied (ship and earth coordinates)
        "alignment": int.from_bytes(bytes(buf[fl + 26 : fl + 28]), "little", signed=True) / 100,  # EA [deg]
        "n_beams": buf[fl + 8],
        "pings": _u16(buf, fl + 10),
        "tpp_s": tpp,
        "pattern": "convex" if cfg & 0x0008 else "concave",
        "orientation": "up" if cfg & 0x0080 else "down",
        "beam_angle": {0: 15.0, 1: 20.0, 2: 30.0}.get((cfg >> 8) & 3, np.nan),
        "firmware": f"{buf[fl + 2]}.{buf[fl + 3]:02d}",
        "serial": int.from_bytes(bytes(buf[fl + 54 : fl + 58]), "little") if fl + 58 <= len(buf) else 0,
    }


def read_pd0(path, ping_interval_s: float | None = None) -> PD0Reading:
    """All good ensembles of a PD0 file (see the module doc). Raises PD0Error for a file with
    none (another format, or truncated before its first complete ensemble)."""
    path = Path(path)
    if not path.is_file():
        raise PD0Error(f"{path}: no such file")
    raw = path.read_bytes()
    buf = np.frombuffer(raw, np.uint8)
    n = len(raw)
    accepted, partial, first_overruns, bad_ck = _scan(buf)
    rows, notes, covered = [], [], 0
    for p, length in accepted:
        rows.append(_ensemble(raw[p : p + length], length))
        covered += length + 2
    if not rows:
        what = (
            "truncated before its first complete ensemble"
            if first_overruns
            else "no PD0 ensemble (7F 7F header with a valid checksum) found — another format?"
        )
        raise PD0Error(f"{path}: {what}")
    rows = [r for r in rows if r is not None]
    if not rows:
        raise PD0Error(f"{path}: no ensemble holds both a fixed and a variable leader")
    undefined = sorted({f for r in rows for f in r["undefined"]})
    kept = [r for r in rows if not r["undefined"]]
    if len(kept) < len(rows):
        notes.append(
            f"{len(rows) - len(kept)} ensemble(s) with values the PD0 format does not define were skipped "
            f"({', '.join(undefined)})"
        )
    seen, rows = set(), []
    for r in kept:  # a record written twice (same ensemble number and clock) is kept once
        key = (r["number"], r["clock"])
        if key not in seen:
            seen.add(key)
            rows.append(r)
    if len(rows) < len(kept):
        notes.append(f"{len(kept) - len(rows)} repeated ensemble(s) (same number and clock) were dropped")
    if not rows:
        raise PD0Error(f"{path}: every ensemble holds values the PD0 format does not define ({', '.join(undefined)})")
    if partial:
        notes.append("the last ensemble is incomplete (file cut short) and was skipped")
    if bad_ck:
        notes.append(f"{bad_ck} candidate ensemble(s) with a failed checksum were skipped")
    skipped = n - covered
    if skipped and not partial:
        notes.append(f"{skipped} byte(s) outside complete ensembles were skipped")
    return _assemble(path, rows, notes, skipped, bad_ck, ping_interval_s)


def _scan(buf: np.ndarray):
    """The complete ensembles of a PD0 byte string, in one pass of numpy over every 7F 7F candidate
    (linear in the file size, whatever its bytes): a candidate is an ensemble when its length fits the
    file and its checksum (the byte sum mod 2^16, from a running uint16 sum) matches; candidates that
    start inside an accepted ensemble are not looked at. Returns ([(start, length)], whether a
    candidate overruns the file's end, whether the first one at byte 0 does, bad-checksum count)."""
    n = len(buf)
    starts = np.flatnonzero((buf[:-1] == 0x7F) & (buf[1:] == 0x7F)) if n > 1 else np.zeros(0, np.int64)
    starts = starts[starts + 6 <= n]
    length = buf[starts + 2].astype(np.int64) | (buf[starts + 3].astype(np.int64) << 8)
    fits = (length >= 6) & (starts + length + 2 <= n)
    over = (length >= 6) & ~fits
    run = np.cumsum(buf, dtype=np.uint16)  # wraps mod 2^16: the checksum's own arithmetic
    p, L = starts[fits], length[fits]
    before = np.where(p > 0, run[np.maximum(p - 1, 0)], 0).astype(np.uint16)
    total = (run[p + L - 1] - before).astype(np.uint16)
    stored = buf[p + L].astype(np.uint16) | (buf[p + L + 1].astype(np.uint16) << 8)
    good = total == stored
    accepted, end = [], 0
    for q, m in zip(p[good].tolist(), L[good].tolist()):
        if q >= end:
            accepted.append((q, m))
            end = q + m + 2
    spans = np.array([(a, a + m + 2) for a, m in accepted], np.int64).reshape(-1, 2)

    def outside(x):  # candidates not inside an accepted ensemble (the ones a reader would look at)
        if not len(spans):
            return np.ones(len(x), bool)
        i = np.searchsorted(spans[:, 0], x, side="right") - 1
        return (i < 0) | (x >= spans[np.maximum(i, 0), 1])

    bad_ck = int(outside(p[~good]).sum()) if len(p) else 0
    partial = bool(outside(starts[over]).any()) if over.any() else False
    first_overruns = bool(over.any() and starts[over][0] == 0)
    return accepted, partial, first_overruns, bad_ck


def _ensemble(ens: bytes, length: int):
    """One ensemble's fields as a dict, or None when it lacks a leader."""
    ntypes = ens[5]
    if 6 + 2 * ntypes > length:
        return None
    fl = vl = bt = None
    for k in range(ntypes):
        off = _u16(ens, 6 + 2 * k)
        if off + 2 > length:
            continue
        tid = _u16(ens, off)
        if tid in FIXED_LEADER and fl is None:
            fl = off
        elif tid == VARIABLE_LEADER:
            vl = off
        elif tid == BOTTOM_TRACK:
            bt = off
    if fl is None or vl is None or fl + 59 > length or vl + 34 > length:
        return None
    row = {
        "fixed": _fixed(ens, fl),
        "number": _u16(ens, vl + 2) + (ens[vl + 11] << 16),
        "clock": _clock(ens, vl, vl + 65 <= length),
        "heading": _u16(ens, vl + 18) / 100,
        "pitch": _i16(ens, vl + 20) / 100,
        "roll": _i16(ens, vl + 22) / 100,
        "bt": None,
    }
    fixed = row["fixed"]
    row["undefined"] = [
        name
        for name, bad in (
            ("beam angle code 3", np.isnan(fixed["beam_angle"])),
            ("number of beams", fixed["n_beams"] not in (3, 4)),
            ("heading >= 360 deg", not 0 <= row["heading"] < 360),
            ("|pitch| > 90 deg", abs(row["pitch"]) > 90),
            ("|roll| > 180 deg", abs(row["roll"]) > 180),
        )
        if bad
    ]
    if bt is not None and bt + 44 <= length:
        rng = np.array([_u16(ens, bt + 16 + 2 * i) for i in range(4)], float)
        if bt + 81 <= length:  # range MSBs (bytes 77-80) on firmware that writes them
            rng += np.array([ens[bt + 77 + i] for i in range(4)], float) * 65536
        row["bt"] = {
            "range_cm": rng,
            "vel_mm": np.array([_i16(ens, bt + 24 + 2 * i) for i in range(4)]),
            "corr": np.array([ens[bt + 32 + i] for i in range(4)]),
            "amp": np.array([ens[bt + 36 + i] for i in range(4)]),
            "pg": np.array([ens[bt + 40 + i] for i in range(4)]),
            "corr_min": ens[bt + 6],
        }
        if (row["bt"]["pg"] > 100).any():
            row["undefined"].append("percent good > 100")
    return row


def _assemble(path, rows, notes, skipped, bad_ck, ping_interval_s=None) -> PD0Reading:
    J = len(rows)
    first = rows[0]["fixed"]
    changes = [j for j in range(1, J) if rows[j]["fixed"] != rows[j - 1]["fixed"]]
    if changes:
        diff = sorted({k for j in changes for k in first if rows[j]["fixed"][k] != rows[j - 1]["fixed"][k]})
        notes.append(
            f"the configuration changes at {len(changes)} ensemble(s) (first at index {changes[0]}; "
            f"fields {diff}); each ensemble keeps its own coordinate system"
        )
    number = np.array([r["number"] for r in rows], np.int64)
    clock = np.array([r["clock"] for r in rows], float)
    interval = first["tpp_s"] * max(first["pings"], 1)
    if ping_interval_s is not None:  # the user's time base, whatever the clock and the file's interval say
        if not (np.isfinite(ping_interval_s) and ping_interval_s > 0):
            raise PD0Error(f"--ping-interval-s {ping_interval_s}: must be a positive number of seconds")
        if np.any(np.diff(number) <= 0):
            raise PD0Error(f"{path}: the ensemble numbers do not increase: --ping-interval-s cannot time them")
        interval = float(ping_interval_s)
        notes.append(f"time from the ensemble numbers x the given ping interval {interval:g} s (--ping-interval-s)")
        ok = np.flatnonzero(np.isfinite(clock))
        start = datetime.datetime.fromtimestamp(clock[ok[0]], datetime.timezone.utc).isoformat() if len(ok) else ""
        time_s, source = (number - number[0]) * interval, "ping_interval"
    elif np.isfinite(clock).all() and np.all(np.diff(clock) >= 0):
        time_s, source = clock - clock[0], "clock"
        start = datetime.datetime.fromtimestamp(clock[0], datetime.timezone.utc).isoformat()
    else:
        if interval <= 0:
            raise PD0Error(
                f"{path}: the ensemble clock is unusable and the ping interval is zero: no time base "
                "(give one with --ping-interval-s)"
            )
        if np.any(np.diff(number) <= 0):
            raise PD0Error(f"{path}: the ensemble clock is unusable and the ensemble numbers do not increase")
        time_s, source = (number - number[0]) * interval, "ensemble_number"
        bad = int((~np.isfinite(clock)).sum())
        notes.append(
            f"the ensemble clock is unusable ({bad} ensemble(s) with an invalid date"
            f"{', or time running backwards' if bad == 0 else ''}); time taken from the ensemble numbers "
            f"x the ping interval {interval:g} s"
        )
        ok = np.flatnonzero(np.isfinite(clock))
        start = (
            datetime.datetime.fromtimestamp(clock[ok[0]] - time_s[ok[0]], datetime.timezone.utc).isoformat()
            if len(ok)
            else ""
        )
    has_bt = np.array([r["bt"] is not None for r in rows])
    nanrow = {
        "range_cm": np.zeros(4),
        "vel_mm": np.full(4, BAD_VELOCITY),
        "corr": np.zeros(4, int),
        "amp": np.zeros(4, int),
        "pg": np.zeros(4, int),
        "corr_min": 0,
    }
    bts = [r["bt"] or nanrow for r in rows]
    vel_mm = np.array([b["vel_mm"] for b in bts])
    return PD0Reading(
        path=str(path),
        number=number,
        time_s=time_s,
        time_source=source,
        start_time_utc=start,
        clock_unix_s=clock,
        coord_sys=np.array([r["fixed"]["coord"] for r in rows]),
        use_tilts=np.array([r["fixed"]["tilts"] for r in rows], bool),
        heading_alignment_deg=np.array([r["fixed"]["alignment"] for r in rows], float),
        has_bottom_track=has_bt,
        bt_velocity_mps=(vel_mm * 0.001).astype(np.float32),
        bt_velocity_bad=vel_mm == BAD_VELOCITY,
        bt_range_m=(np.array([b["range_cm"] for b in bts]) * 0.01).astype(np.float32),
        bt_correlation=np.array([b["corr"] for b in bts], np.uint8),
        bt_amplitude=np.array([b["amp"] for b in bts], np.uint8),
        bt_percent_good=np.array([b["pg"] for b in bts], np.uint8),
        bt_corr_min=np.array([b["corr_min"] for b in bts], np.uint8),
        heading_deg=np.array([r["heading"] for r in rows], np.float32),
        pitch_deg=np.array([r["pitch"] for r in rows], np.float32),
        roll_deg=np.array([r["roll"] for r in rows], np.float32),
        ping_interval_s=float(interval),
        beam_angle_deg=float(first["beam_angle"]),
        beam_pattern=first["pattern"],
        orientation=first["orientation"],
        n_beams=int(first["n_beams"]),
        serial_number=int(first["serial"]),
        firmware=first["firmware"],
        n_skipped_bytes=int(skipped),
        n_bad_checksum=int(bad_ck),
        notes=notes,
    )
