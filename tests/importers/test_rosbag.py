"""`auvsim import rosbag`: a generated dataset written to a ROS 2 bag (with rosbags, in ROS's own
frames: world ENU, body FLU) and imported back equals the dataset to 1e-9; bad mappings and bags
are refused by name."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from auvsim import frames
from auvsim.data import generate as datagen
from auvsim.data.config import load_preset
from auvsim.data.reader import open_dataset
from auvsim.importers.rosbag import ENU_TO_NED, FLU_TO_FRD, main

rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag2 import Writer  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

STORE = get_typestore(Stores.ROS2_HUMBLE)
T = STORE.types
VENDOR_MSG = "std_msgs/Header header\nfloat64 vx\nfloat64 vy\nfloat64 vz\nbool ok\n"

MAPPING = """
vehicle = "snapir_a18d"
[dvl]
topic = "/dvl/twist"
[navigation]
topic = "/odometry"
[imu]
topic = "/imu/data"
[depth]
topic = "/depth"
"""


def _stamp(t: float):
    ns = int(round(t * 1e9))
    return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), ns


def _header(t: float, frame: str = "base_link"):
    stamp, ns = _stamp(t)
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame), ns


def _v3(v):
    return T["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def write_bag(path: Path, data: dict, vendor: bool = False) -> None:
    """One generated trajectory as ROS 2 messages in ROS's frames (FRD -> FLU, NED -> ENU)."""
    tr, dv, imu, dep = data["truth"], data["dvl"], data["imu"], data["depth"]
    if vendor:
        STORE.register(get_types_from_msg(VENDOR_MSG, "vendor_msgs/msg/DVL"))
    with Writer(path, version=9) as w:
        odom = w.add_connection("/odometry", "nav_msgs/msg/Odometry", typestore=STORE)
        dvl_type = "vendor_msgs/msg/DVL" if vendor else "geometry_msgs/msg/TwistWithCovarianceStamped"
        twist = w.add_connection("/dvl/twist", dvl_type, typestore=STORE)
        imu_c = w.add_connection("/imu/data", "sensor_msgs/msg/Imu", typestore=STORE)
        depth = w.add_connection("/depth", "std_msgs/msg/Float64", typestore=STORE)
        C = frames.quat_to_rotmat(tr["q_nb"])  # body FRD -> NED
        R = ENU_TO_NED @ C @ FLU_TO_FRD  # body FLU -> ENU
        eul = frames.rotmat_to_euler(R)
        q = frames.euler_to_quat(eul[:, 0], eul[:, 1], eul[:, 2])
        pos = tr["pos_ned_m"] @ ENU_TO_NED
        v_flu = tr["v_b_mps"] @ FLU_TO_FRD
        for k, t in enumerate(tr["time_s"]):
            h, ns = _header(t, "odom")
            pose = T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=pos[k, 0], y=pos[k, 1], z=pos[k, 2]),
                orientation=T["geometry_msgs/msg/Quaternion"](w=q[k, 0], x=q[k, 1], y=q[k, 2], z=q[k, 3]),
            )
            tw = T["geometry_msgs/msg/Twist"](linear=_v3(v_flu[k]), angular=_v3(np.zeros(3)))
            msg = T["nav_msgs/msg/Odometry"](
                header=h,
                child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=np.zeros(36)),
            )
            w.write(odom, ns, STORE.serialize_cdr(msg, msg.__msgtype__))
        v = dv["velocity_body_mps"] @ FLU_TO_FRD
        for k, t in enumerate(dv["time_s"]):
            h, ns = _header(t, "dvl")
            if vendor:
                ok = bool(dv["bottom_lock"][k])
                vx, vy, vz = (float(x) if ok else 0.0 for x in v[k])
                msg = T["vendor_msgs/msg/DVL"](header=h, vx=vx, vy=vy, vz=vz, ok=ok)
            else:
                tw = T["geometry_msgs/msg/Twist"](linear=_v3(v[k]), angular=_v3(np.zeros(3)))
                msg = T["geometry_msgs/msg/TwistWithCovarianceStamped"](
                    header=h, twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=np.zeros(36))
                )
            w.write(twist, ns + 3_000_000, STORE.serialize_cdr(msg, msg.__msgtype__))  # received 3 ms later
        f, g = imu["specific_force_mps2"] @ FLU_TO_FRD, imu["angular_rate_radps"] @ FLU_TO_FRD
        for k, t in enumerate(imu["time_s"]):
            h, ns = _header(t)
            msg = T["sensor_msgs/msg/Imu"](
                header=h,
                orientation=T["geometry_msgs/msg/Quaternion"](w=1.0, x=0.0, y=0.0, z=0.0),
                orientation_covariance=np.full(9, -1.0),
                angular_velocity=_v3(g[k]),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=_v3(f[k]),
                linear_acceleration_covariance=np.zeros(9),
            )
            w.write(imu_c, ns, STORE.serialize_cdr(msg, msg.__msgtype__))
        for k, t in enumerate(dep["time_s"]):
            msg = T["std_msgs/msg/Float64"](data=float(dep["depth_m"][k]))
            w.write(depth, _stamp(t)[1], STORE.serialize_cdr(msg, msg.__msgtype__))  # no header: the bag's time


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    cfg = load_preset("quick")
    cfg["dataset"].update({"trajectories": 1, "duration_s": 20.0, "batch_size": 1})
    cfg["dvl"]["outages"] = [{"start_s": 8.0, "end_s": 11.0, "beams": "all"}]  # dropouts travel too
    p = tmp_path_factory.mktemp("gen") / "g.h5"
    datagen.generate(cfg, p, progress=False)
    with open_dataset(p) as ds:
        return ds.load("000000")


def _imported(tmp_path, generated, vendor=False, mapping=MAPPING):
    bag = tmp_path / "run1"
    write_bag(bag, generated, vendor)
    mp = tmp_path / "map.toml"
    mp.write_text(mapping)
    if vendor:
        (tmp_path / "DVL.msg").write_text(VENDOR_MSG)
    out = tmp_path / "x.h5"
    assert main([str(bag), "--mapping", str(mp), "--out", str(out), "-q"]) == 0
    with open_dataset(out) as ds:
        assert ds.trajectories() == ["bag01"]
        return ds.load("bag01"), ds.file["trajectories/bag01"].attrs["time_origin_ns"]


def test_a_generated_dataset_round_trips_through_a_ros2_bag(tmp_path, generated):
    got, t0 = _imported(tmp_path, generated)
    tr, g = generated["truth"], got["truth"]
    assert t0 == 0
    assert np.abs(g["time_s"] - tr["time_s"]).max() < 1e-9
    assert np.abs(g["pos_ned_m"] - tr["pos_ned_m"]).max() < 1e-9
    assert np.abs(frames.quat_to_rotmat(g["q_nb"]) - frames.quat_to_rotmat(tr["q_nb"])).max() < 1e-9
    assert np.abs(g["v_b_mps"] - tr["v_b_mps"]).max() < 1e-9
    dv, gd = generated["dvl"], got["dvl"]
    assert np.abs(gd["time_s"] - dv["time_s"]).max() < 1e-9  # header stamps, not the receive times
    lock = dv["bottom_lock"].astype(bool)
    assert (~lock).sum() >= 2 and np.array_equal(gd["bottom_lock"].astype(bool), lock)
    assert np.abs(gd["velocity_body_mps"][lock] - dv["velocity_body_mps"][lock]).max() < 1e-9
    assert np.isnan(gd["velocity_body_mps"][~lock]).all()
    for k in ("specific_force_mps2", "angular_rate_radps"):
        assert np.abs(got["imu"][k] - generated["imu"][k]).max() < 1e-9
    assert np.abs(got["imu"]["time_s"] - generated["imu"]["time_s"]).max() < 1e-9
    assert np.abs(got["depth"]["depth_m"] - generated["depth"]["depth_m"]).max() < 1e-9
    # labels differentiated from the reference navigation, as for sea data: close to the simulator's
    err = np.abs(gd["vdot_b_mps2"][lock] - dv["vdot_b_mps2"][lock]).max()
    assert err < 0.05, err


def test_a_vendor_dvl_message_is_read_from_its_msg_text(tmp_path, generated):
    """A DVL message of a vendor's own type, given by its .msg text: three scalar fields and a validity
    flag (a dropout publishes zeros with ok = false: imported as a dropout, NaN)."""
    mapping = MAPPING.replace(
        '[dvl]\ntopic = "/dvl/twist"',
        '[dvl]\ntopic = "/dvl/twist"\nmsgtype = "vendor_msgs/msg/DVL"\nmsgdef = "DVL.msg"\n'
        'velocity = "vx,vy,vz"\nvalid = "ok"',
    )
    got, _ = _imported(tmp_path, generated, vendor=True, mapping=mapping)
    dv, gd = generated["dvl"], got["dvl"]
    lock = dv["bottom_lock"].astype(bool)
    assert np.array_equal(gd["bottom_lock"].astype(bool), lock) and np.isnan(gd["velocity_body_mps"][~lock]).all()
    assert np.abs(gd["velocity_body_mps"][lock] - dv["velocity_body_mps"][lock]).max() < 1e-9


def test_bad_mappings_and_bags_are_refused_by_name(tmp_path, generated, capsys):
    bag = tmp_path / "run1"
    write_bag(bag, generated)
    cases = [
        (MAPPING.replace('"/depth"', '"/nowhere"'), "no topic /nowhere"),
        (MAPPING + "\n[sonar]\ntopic = '/s'\n", "unknown section(s) ['sonar']"),
        (MAPPING.replace('[imu]\ntopic = "/imu/data"', '[imu]\ntopic = "/imu/data"\nbody = "rfu"'), "'rfu'"),
        (MAPPING.replace("[dvl]\ntopic", '[dvl]\nvelocity = "twist.nothing"\ntopic'), "no field 'twist.nothing'"),
    ]
    for k, (text, needle) in enumerate(cases):
        mp = tmp_path / f"m{k}.toml"
        mp.write_text(text)
        assert main([str(bag), "--mapping", str(mp), "--out", str(tmp_path / f"o{k}.h5")]) == 2
        err = capsys.readouterr().err
        assert needle in err and "Traceback" not in err, err
        assert not (tmp_path / f"o{k}.h5").exists()
    mp = tmp_path / "m.toml"
    mp.write_text(MAPPING)
    assert main([str(tmp_path / "missing"), "--mapping", str(mp), "--out", str(tmp_path / "o.h5")]) == 2
    assert "no such bag" in capsys.readouterr().err
    (tmp_path / "notabag").mkdir()
    assert main([str(tmp_path / "notabag"), "--mapping", str(mp), "--out", str(tmp_path / "o.h5")]) == 2
    assert "not a readable ROS bag" in capsys.readouterr().err
