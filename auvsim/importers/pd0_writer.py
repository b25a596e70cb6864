"""Write RDI PD0 files: bottom-track ensembles from arrays, or a dataset trajectory with its reference.

    python -m auvsim.importers.pd0_writer --data data/quick.h5 --trajectory 000000 --out dir/
        -> dir/000000.000 (PD0, beam coordinates) and dir/000000_nav.csv (reference navigation)

The ensembles hold a fixed leader, a variable leader and a bottom track (the
layout of auvsim.importers.pd0_format) and nothing
else; that is enough for auvsim's reader and for the worked example in
docs/real_data.md. Velocities are quantised to 1 mm/s and ranges to 1 cm as in
a real file; -32768 marks a bad value. The export maps the DVL frame to RDI's
instrument frame with the inverse of auvsim.importers.pd0.INST_TO_DVL_DOWN and
writes the bottom's velocity (the negative of the vehicle's) along RDI's beams 1-4.
"""

from __future__ import annotations

import datetime
import sys
from pathlib import Path

import numpy as np

from auvsim import console
from auvsim.importers.pd0_format import BAD_VELOCITY, COORD_SYSTEMS, beam_to_instrument


def _fixed_leader(coord: str, beam_angle_deg: float, tpp_s: float, serial: int = 12345) -> bytearray:
    b = bytearray(59)
    b[0:2] = (0x0000).to_bytes(2, "little")
    b[2], b[3] = 51, 41  # firmware 51.41
    angle_code = {15.0: 0, 20.0: 1, 30.0: 2}[float(beam_angle_deg)]
    cfg = 0x0008 | (angle_code << 8) | 0x4000  # convex, down-facing, 4 beams Janus
    b[4:6] = cfg.to_bytes(2, "little")
    b[8] = 4  # beams
    b[9] = 0  # no profile cells
    b[10:12] = (1).to_bytes(2, "little")  # pings per ensemble
    minutes, rest = divmod(round(tpp_s * 100), 6000)
    b[22], b[23], b[24] = minutes, rest // 100, rest % 100
    b[25] = (COORD_SYSTEMS.index(coord) << 3) | 0x07  # tilts, 3-beam, bin mapping
    b[54:58] = int(serial).to_bytes(4, "little")
    b[58] = int(beam_angle_deg)
    return b


def _variable_leader(number: int, when: datetime.datetime | None, heading, pitch, roll, bad_clock=False) -> bytearray:
    b = bytearray(65)
    b[0:2] = (0x0080).to_bytes(2, "little")
    b[2:4] = (number & 0xFFFF).to_bytes(2, "little")
    b[11] = (number >> 16) & 0xFF
    if when is not None:
        cs = when.microsecond // 10000
        b[4:11] = bytes([when.year % 100, when.month, when.day, when.hour, when.minute, when.second, cs])
        b[57:65] = bytes(
            [when.year // 100, when.year % 100, when.month, when.day, when.hour, when.minute, when.second, cs]
        )
    if bad_clock or when is None:
        b[5] = b[59] = 0  # month 0: not a date
        b[6] = b[60] = 45
    b[14:16] = (1500).to_bytes(2, "little")
    b[18:20] = (round(heading * 100) % 36000).to_bytes(2, "little")
    b[20:22] = int(round(pitch * 100)).to_bytes(2, "little", signed=True)
    b[22:24] = int(round(roll * 100)).to_bytes(2, "little", signed=True)
    return b


def _bottom_track(vel_mm, range_cm, corr, pg, corr_min=220) -> bytearray:
    b = bytearray(81)
    b[0:2] = (0x0600).to_bytes(2, "little")
    b[2:4] = (1).to_bytes(2, "little")
    b[6] = corr_min
    for i in range(4):
        rc = int(range_cm[i])
        b[16 + 2 * i : 18 + 2 * i] = (rc & 0xFFFF).to_bytes(2, "little")
        b[77 + i] = (rc >> 16) & 0xFF
        b[24 + 2 * i : 26 + 2 * i] = int(vel_mm[i]).to_bytes(2, "little", signed=True)
        b[32 + i], b[40 + i] = int(corr[i]), int(pg[i])
    return b


def encode_ensemble(parts: list[bytes]) -> bytes:
    """One ensemble (header, data types, checksum) from its data types."""
    n = len(parts)
    head = 6 + 2 * n
    offsets, pos = [], head
    for p in parts:
        offsets.append(pos)
        pos += len(p)
    length = pos
    out = bytearray(b"\x7f\x7f") + length.to_bytes(2, "little") + bytes([0, n])
    for o in offsets:
        out += o.to_bytes(2, "little")
    for p in parts:
        out += p
    return bytes(out + (sum(out) & 0xFFFF).to_bytes(2, "little"))


def pd0_bytes(
    time_s,
    bt_velocity_mps,
    range_m,
    coord="beam",
    beam_angle_deg=30.0,
    start=None,
    heading_deg=None,
    pitch_deg=None,
    roll_deg=None,
    numbers=None,
    bad_clock=(),
    tpp_s=None,
) -> bytes:
    """A PD0 byte string: one ensemble per row of bt_velocity_mps [J, 4] (file coordinates, the
    bottom relative to the instrument; NaN -> the bad-value flag) and range_m [J, 4] (vertical,
    0 = no detection). `bad_clock`: ensemble indices whose clock is written as an invalid date."""
    J = len(time_s)
    start = start or datetime.datetime(2026, 6, 8, 10, 0, 0, tzinfo=datetime.timezone.utc)
    tpp = tpp_s if tpp_s is not None else (float(np.median(np.diff(time_s))) if J > 1 else 1.0)
    zeros = np.zeros(J)
    heading_deg, pitch_deg, roll_deg = (
        zeros if a is None else np.asarray(a, float) for a in (heading_deg, pitch_deg, roll_deg)
    )
    numbers = np.arange(1, J + 1) if numbers is None else numbers
    fixed = bytes(_fixed_leader(coord, beam_angle_deg, tpp))
    vel = np.where(np.isfinite(bt_velocity_mps), np.round(np.nan_to_num(bt_velocity_mps) * 1000), BAD_VELOCITY)
    rng = np.round(np.nan_to_num(range_m) * 100)
    good = vel != BAD_VELOCITY
    bad_clock = set(bad_clock)
    out = bytearray()
    for j in range(J):
        when = start + datetime.timedelta(seconds=round(float(time_s[j]), 2))
        vl = _variable_leader(int(numbers[j]), when, heading_deg[j], pitch_deg[j], roll_deg[j], j in bad_clock)
        bt = _bottom_track(vel[j], rng[j], np.where(good[j], 250, 0), np.where(good[j], 100, 0))
        out += encode_ensemble([fixed, bytes(vl), bytes(bt)])
    return bytes(out)


def export_trajectory(data, trajectory: str, out_dir, beam_angle_deg: float = 30.0) -> tuple[Path, Path]:
    """A dataset trajectory as a PD0 file in beam coordinates plus its reference navigation CSV
    (time s from the first ping, as the PD0 importer counts it; north/east/down m, vn/ve/vd m/s,
    roll/pitch/yaw deg); returns both paths."""
    from auvsim import frames
    from auvsim.data.reader import open_dataset
    from auvsim.importers.pd0 import INST_TO_DVL_DOWN

    with open_dataset(data) as ds:
        tr = ds.load(trajectory, groups=("truth", "dvl"))
    d, t = tr["dvl"], tr["truth"]
    v_dvl = np.where(d["bottom_lock"].astype(bool)[:, None], d["velocity_dvl_mps"], np.nan)
    v_inst_bottom = -(v_dvl @ INST_TO_DVL_DOWN)  # DVL -> instrument is the transpose
    U = np.linalg.inv(beam_to_instrument(beam_angle_deg))[:, :3]  # beam unit vectors, instrument frame
    beams = v_inst_bottom @ U.T
    alt = d.get("altitude_m", np.full(len(v_dvl), 20.0))
    rng = np.where(np.isfinite(beams), np.nan_to_num(alt)[:, None], 0.0)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pd0 = out_dir / f"{trajectory}.000"
    pd0.write_bytes(pd0_bytes(d["time_s"], beams, rng, "beam", beam_angle_deg))
    nav = out_dir / f"{trajectory}_nav.csv"
    eul = np.rad2deg(t["euler_rad"])
    v_ned = frames.apply(frames.quat_to_rotmat(t["q_nb"]), t["v_b_mps"])
    cols = np.column_stack([t["time_s"] - d["time_s"][0], t["pos_ned_m"], v_ned, eul])  # PD0 time base
    np.savetxt(
        nav,
        cols,
        delimiter=",",
        fmt="%.9g",
        header="t_s,north_m,east_m,down_m,vn_mps,ve_mps,vd_mps,roll_deg,pitch_deg,yaw_deg",
        comments="",
    )
    return pd0, nav


NAV_MAPPING = """# reference navigation written by auvsim.importers.pd0_writer
[truth]
time = ["t_s", "s"]
north = ["north_m", "m"]
east = ["east_m", "m"]
down = ["down_m", "m"]
vn = ["vn_mps", "m/s"]
ve = ["ve_mps", "m/s"]
vd = ["vd_mps", "m/s"]
roll = ["roll_deg", "deg"]
pitch = ["pitch_deg", "deg"]
yaw = ["yaw_deg", "deg"]
"""


def main(argv=None) -> int:
    ap = console.parser(prog="python -m auvsim.importers.pd0_writer", description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--trajectory", nargs="+", required=True)
    ap.add_argument("--out", required=True, help="output folder")
    args = ap.parse_args(argv)
    from auvsim.data.reader import DatasetError

    try:
        for tid in args.trajectory:
            pd0, nav = export_trajectory(args.data, tid, args.out)
            print(f"{pd0}  {nav}")
    except DatasetError as exc:
        return console.error("pd0_writer", exc)
    (Path(args.out) / "nav_mapping.toml").write_text(NAV_MAPPING)
    print(Path(args.out) / "nav_mapping.toml")
    return 0


if __name__ == "__main__":
    sys.exit(main())
