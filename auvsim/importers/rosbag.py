"""`auvsim import rosbag BAG... --mapping map.toml --out X.h5`: ROS bags into the dataset format.

Reads ROS 2 bags (a folder with metadata.yaml and .db3 or .mcap) and ROS 1 .bag files through
`rosbags` (pure Python; no ROS install), one trajectory per bag. The mapping (TOML) names the
topics and, where they are not ROS's own conventions, the frames:

    vehicle = "my_auv"               # optional, stored as the trajectories' vehicle
    [dvl]                            # required
    topic = "/dvl/twist"             # geometry_msgs/msg/TwistWithCovarianceStamped by default
    velocity = "twist.twist.linear"  # the field (x, y, z) holding the bottom-track velocity [m/s],
                                     #   or three scalar fields, e.g. "vx,vy,vz"
    valid = ""                       # optional boolean field: false (or a NaN velocity) is a dropout
    body = "flu"                     # the velocity's body axes: flu (REP 103, base_link) or frd
    msgtype = ""                     # a vendor message: its type name and the path of its .msg text
    msgdef = ""                      #   (relative to the mapping file)
    [navigation]                     # optional: reference navigation, nav_msgs/msg/Odometry
    topic = "/odometry"              #   -> truth and both labels (differentiated, as for sea data)
    world = "enu"                    # the pose's world axes: enu (REP 103) or ned
    body = "flu"                     # the pose's and the twist's body axes (child_frame_id)
    [imu]                            # optional: sensor_msgs/msg/Imu -> the imu group
    topic = "/imu/data"
    body = "flu"
    [depth]                          # optional: a scalar [m]
    topic = "/depth"                 # std_msgs/msg/Float64 by default
    field = "data"
    stamp = "bag"                    # "bag": the bag's receive time; or a header field, e.g. header.stamp
    positive = "down"                # down (a depth) or up (an altitude above the origin)

Message stamps (header.stamp, nanoseconds) are used where a message has them; times in the file
start at the earliest stamp of the bag's mapped topics (root attribute time_origin_ns: that stamp,
in nanoseconds of the bag's clock). Everything is converted to the dataset's frames: world NED,
body FRD (auvsim.frames). Problems raise RecordingError naming the bag, topic or field.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from auvsim import console, frames, tomlio
from auvsim.importers.csv import check_output, labelled_trajectory, select_splits
from auvsim.importers.recording import RecordingError, add_split_options, import_summary, write_dataset

#: mapping sections: key -> default ("" : not given)
SECTIONS = {
    "dvl": {"topic": None, "velocity": "twist.twist.linear", "valid": "", "body": "flu", "msgtype": "", "msgdef": ""},
    "navigation": {"topic": None, "world": "enu", "body": "flu"},
    "imu": {"topic": None, "body": "flu"},
    "depth": {"topic": None, "field": "data", "stamp": "bag", "positive": "down"},
}
FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])  # body FLU -> FRD (and back: its own inverse)
ENU_TO_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # world ENU -> NED (its own inverse)


def load_rosbag_mapping(path) -> dict:
    """The mapping file, checked: {section: {key: value}} with defaults, absent sections None."""
    raw = tomlio.read(path, "mapping file", RecordingError)
    unknown = sorted(set(raw) - set(SECTIONS) - {"vehicle"})
    if unknown:
        raise RecordingError(f"{path}: unknown section(s) {unknown} (known: vehicle, {', '.join(SECTIONS)})")
    out = {"vehicle": str(raw.get("vehicle", "unknown")), "path": str(path)}
    for name, keys in SECTIONS.items():
        sec = raw.get(name)
        if sec is None:
            out[name] = None
            continue
        if not isinstance(sec, dict):
            raise RecordingError(f"{path}: [{name}] must be a table")
        bad = sorted(set(sec) - set(keys))
        if bad:
            raise RecordingError(f"{path}: [{name}] unknown key(s) {bad} (known: {sorted(keys)})")
        if not isinstance(sec.get("topic"), str) or not sec["topic"]:
            raise RecordingError(f'{path}: [{name}] needs topic = "/its/topic"')
        out[name] = {k: sec.get(k, d) for k, d in keys.items()}
        for k in ("body", "world"):
            allowed = ("flu", "frd") if k == "body" else ("enu", "ned")
            if k in out[name] and out[name][k] not in allowed:
                raise RecordingError(f"{path}: [{name}] {k} = {out[name][k]!r} is not one of {list(allowed)}")
    if out["dvl"] is None:
        raise RecordingError(f"{path}: no [dvl] section: nothing to import")
    d = out["depth"]
    if d is not None and d["positive"] not in ("down", "up"):
        raise RecordingError(f"{path}: [depth] positive = {d['positive']!r} is not 'down' or 'up'")
    if bool(out["dvl"]["msgtype"]) != bool(out["dvl"]["msgdef"]):
        raise RecordingError(f"{path}: [dvl] a vendor message needs both msgtype and msgdef")
    return out


def _typestore(mapping: dict):
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    except ImportError:
        raise RecordingError("auvsim import rosbag needs the 'rosbags' package (pip install rosbags)") from None
    store = get_typestore(Stores.ROS2_HUMBLE)
    dvl = mapping["dvl"]
    if dvl["msgdef"]:
        p = Path(mapping["path"]).parent / dvl["msgdef"]
        if not p.is_file():
            raise RecordingError(f"{mapping['path']}: [dvl] msgdef {p} does not exist")
        try:
            store.register(get_types_from_msg(p.read_text(), dvl["msgtype"]))
        except Exception as exc:  # rosbags raises its own parse errors
            raise RecordingError(f"{p}: not a message definition for {dvl['msgtype']} ({exc})") from None
    return store


def _field(msg, path: str, where: str):
    obj = msg
    for part in path.split("."):
        if not hasattr(obj, part):
            raise RecordingError(f"{where}: the message has no field {path!r} (no {part!r})")
        obj = getattr(obj, part)
    return obj


def _vector(msg, path: str, where: str) -> list:
    if "," in path:  # three scalar fields
        parts = [p.strip() for p in path.split(",")]
        if len(parts) != 3:
            raise RecordingError(f"{where}: velocity {path!r}: give one vector field or three scalar fields")
        return [float(_field(msg, p, where)) for p in parts]
    v = _field(msg, path, where)
    try:
        return [float(v.x), float(v.y), float(v.z)]
    except AttributeError:
        raise RecordingError(f"{where}: field {path!r} is not a vector with x, y, z") from None


def _stamp_ns(msg, bag_ns: int, path: str = "header.stamp") -> int:
    if path == "bag":
        return int(bag_ns)
    st = msg
    for part in path.split("."):
        st = getattr(st, part, None)
        if st is None:
            return int(bag_ns)  # no header: the bag's receive time
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def read_topics(bag: Path, mapping: dict) -> dict:
    """{section: {"t_ns": [K] int, ...arrays}} of the mapped topics of one bag, in stamp order."""
    try:
        from rosbags.highlevel import AnyReader, AnyReaderError
    except ImportError:
        raise RecordingError("auvsim import rosbag needs the 'rosbags' package (pip install rosbags)") from None
    store = _typestore(mapping)
    rows = {name: [] for name, sec in mapping.items() if name in SECTIONS and sec is not None}
    try:
        reader = AnyReader([bag], default_typestore=store)
        reader.open()
    except (AnyReaderError, OSError, ValueError) as exc:
        raise RecordingError(f"{bag}: not a readable ROS bag ({exc})") from None
    try:
        topics = {c.topic: c for c in reader.connections}
        conns = {}
        for name in rows:
            topic = mapping[name]["topic"]
            if topic not in topics:
                raise RecordingError(f"{bag}: no topic {topic} for [{name}] (topics: {sorted(topics)})")
            conns[topic] = name
        for conn, bag_ns, raw in reader.messages(connections=[topics[t] for t in conns]):
            name, sec = conns[conn.topic], mapping[conns[conn.topic]]
            where = f"{bag} {conn.topic} ({conn.msgtype})"
            msg = reader.deserialize(raw, conn.msgtype)
            rows[name].append(_row(name, sec, msg, bag_ns, where))
    finally:
        reader.close()
    out = {}
    for name, rs in rows.items():
        if len(rs) < 3:
            raise RecordingError(f"{bag}: {mapping[name]['topic']} has {len(rs)} message(s); a recording needs 3")
        rs.sort(key=lambda r: r[0])
        out[name] = {"t_ns": np.array([r[0] for r in rs], np.int64), "values": [r[1:] for r in rs]}
    return out


def _row(name: str, sec: dict, msg, bag_ns: int, where: str) -> tuple:
    if name == "dvl":
        valid = bool(_field(msg, sec["valid"], where)) if sec["valid"] else True
        return (_stamp_ns(msg, bag_ns), _vector(msg, sec["velocity"], where), valid)
    if name == "navigation":
        q = _field(msg, "pose.pose.orientation", where)
        p = _vector(msg, "pose.pose.position", where)
        return (_stamp_ns(msg, bag_ns), p, [q.w, q.x, q.y, q.z], _vector(msg, "twist.twist.linear", where))
    if name == "imu":
        return (
            _stamp_ns(msg, bag_ns),
            _vector(msg, "linear_acceleration", where),
            _vector(msg, "angular_velocity", where),
        )
    return (_stamp_ns(msg, bag_ns, sec["stamp"]), float(_field(msg, sec["field"], where)))


def _body(v: np.ndarray, body: str) -> np.ndarray:
    """Vectors [K, 3] in the mapping's body axes -> body FRD."""
    return v @ FLU_TO_FRD if body == "flu" else v


def trajectory(topics: dict, mapping: dict, force: bool = False) -> tuple[dict, int]:
    """One bag's groups in the dataset layout and its time origin [ns]."""
    t0 = min(int(s["t_ns"][0]) for s in topics.values())

    def seconds(s):
        return (s["t_ns"] - t0) * 1e-9

    d = topics["dvl"]
    v = _body(np.array([r[0] for r in d["values"]], float), mapping["dvl"]["body"])
    lock = np.isfinite(v).all(axis=1) & np.array([r[1] for r in d["values"]])
    v[~lock] = np.nan
    dvl = {
        "time_s": seconds(d),
        "velocity_dvl_mps": v.copy(),
        "velocity_body_mps": v,
        "bottom_lock": lock.astype(np.uint8),
    }
    groups = {"dvl": dvl}
    if mapping["navigation"] is not None:
        n, sec = topics["navigation"], mapping["navigation"]
        pos = np.array([r[0] for r in n["values"]], float)
        q = np.array([r[1] for r in n["values"]], float)
        R = frames.quat_to_rotmat(q / np.linalg.norm(q, axis=1, keepdims=True))  # body -> world, their axes
        if sec["world"] == "enu":
            pos, R = pos @ ENU_TO_NED, ENU_TO_NED @ R
        if sec["body"] == "flu":
            R = R @ FLU_TO_FRD
        v_b = _body(np.array([r[2] for r in n["values"]], float), sec["body"])
        v_ned = frames.apply(R, v_b)
        eul = frames.rotmat_to_euler(R)
        truth = {"time_s": seconds(n), "north": pos[:, 0], "east": pos[:, 1], "down": pos[:, 2],
                 "roll": eul[:, 0], "pitch": eul[:, 1], "yaw": eul[:, 2],
                 "vn": v_ned[:, 0], "ve": v_ned[:, 1], "vd": v_ned[:, 2]}  # fmt: skip
        groups = labelled_trajectory(dvl, truth, force)
    if mapping["imu"] is not None:
        m, body = topics["imu"], mapping["imu"]["body"]
        groups["imu"] = {
            "time_s": seconds(m),
            "specific_force_mps2": _body(np.array([r[0] for r in m["values"]], float), body),
            "angular_rate_radps": _body(np.array([r[1] for r in m["values"]], float), body),
        }
    if mapping["depth"] is not None:
        z = topics["depth"]
        sign = 1.0 if mapping["depth"]["positive"] == "down" else -1.0
        groups["depth"] = {"time_s": seconds(z), "depth_m": sign * np.array([r[0] for r in z["values"]], float)}
    return groups, t0


def import_rosbags(paths, mapping_path, out, train="", val="", test="", overwrite=False, force=False) -> dict:
    """Import bags (one trajectory each, ids bag01, bag02 ... in the order given) into one file."""
    out = Path(out)
    check_output(out, overwrite)
    mapping = load_rosbag_mapping(mapping_path)
    bags = [Path(p) for p in paths]
    for b in bags:
        if not b.exists():
            raise RecordingError(f"{b}: no such bag (a ROS 2 bag folder or a ROS 1 .bag file)")
    splits = select_splits(len(bags), "bag", train, val, test)
    trajs, split_of, attrs = {}, {}, {}
    for k, bag in enumerate(bags, start=1):
        if k not in splits:
            continue
        tid = f"bag{k:02d}"
        try:
            trajs[tid], t0 = trajectory(read_topics(bag, mapping), mapping, force)
        except RecordingError as exc:
            raise RecordingError(f"{bag}: {exc}" if str(bag) not in str(exc) else str(exc)) from None
        split_of[tid] = splits[k]
        attrs[tid] = {"time_origin_ns": t0, "source_file": str(bag)}
    labels = "none" if mapping["navigation"] is None else "vdot_b,a_inertial_b"
    source = {
        "name": "rosbag",
        "vehicle": mapping["vehicle"],
        "mapping": mapping["path"],
        "inputs": [str(b) for b in bags],
    }
    write_dataset(out, trajs, split_of, source, labels=labels, attrs=attrs)
    return import_summary(out, trajs, split_of, labels, groups=sorted({g for t in trajs.values() for g in t}))


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim import rosbag", description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="+", help="ROS 2 bag folders or ROS 1 .bag files, one trajectory each")
    ap.add_argument("--mapping", required=True, help="TOML mapping of topics and frames (see the module doc)")
    ap.add_argument("--out", required=True)
    add_split_options(ap, "bags")
    args = ap.parse_args(argv)
    try:
        summary = import_rosbags(
            args.paths, args.mapping, args.out, args.train, args.val, args.test, args.overwrite, args.force
        )
    except RecordingError as exc:
        return console.error("auvsim import rosbag", exc)
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
