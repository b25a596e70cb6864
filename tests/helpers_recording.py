"""A hand-built recording in the sea-import layout whose DVL leads its reference by a known latency.

The vehicle's body velocity is a sum of sines (surge, sway, heave; slow yaw and pitch), the
reference is sampled at 1 Hz like Snapir's, and the DVL stamped s reads the body velocity at
the measured instant s − τ (τ < 0: the DVL leads), plus white noise."""

from __future__ import annotations

import numpy as np

from auvsim import frames
from auvsim.importers.recording import build_trajectory, write_dataset


def body_velocity(t):
    """[K, 3] body FRD velocity (m/s) of the hand-built vehicle at times t (s)."""
    return np.column_stack(
        [
            1.5 + 0.3 * np.sin(2 * np.pi * t / 40.0),
            0.2 * np.sin(2 * np.pi * t / 60.0 + 1.0),
            0.1 * np.sin(2 * np.pi * t / 25.0),
        ]
    )


def attitude(t):
    """(roll, pitch, yaw) [K] in rad."""
    return 0.02 * np.sin(2 * np.pi * t / 30.0), 0.05 * np.sin(2 * np.pi * t / 50.0), 0.3 * np.sin(2 * np.pi * t / 90.0)


def recording_arrays(latency_s: float, n: int = 240, noise_mps: float = 0.005, seed: int = 0) -> dict:
    t = np.arange(float(n))
    roll, pitch, yaw = attitude(t)
    C = frames.euler_to_rotmat(roll, pitch, yaw)
    v_ned = frames.apply(C, body_velocity(t))
    truth = {
        "time_s": t,
        "north": np.cumsum(v_ned[:, 0]),
        "east": np.cumsum(v_ned[:, 1]),
        "down": 10 + np.cumsum(v_ned[:, 2]),
        "vn": v_ned[:, 0],
        "ve": v_ned[:, 1],
        "vd": v_ned[:, 2],
        "roll": roll,
        "pitch": pitch,
        "yaw": yaw,
    }
    y = body_velocity(t - latency_s) + np.random.default_rng(seed).normal(0, noise_mps, (n, 3))
    return build_trajectory({"time_s": t, "vx": y[:, 0], "vy": y[:, 1], "vz": y[:, 2]}, truth)


def write_recording(path, latencies: dict, splits: dict | None = None, n: int = 240) -> None:
    """A dataset file at path with one trajectory per {id: latency_s}; splits {id: split} (default train)."""
    trajs = {tid: recording_arrays(lat, n, seed=i) for i, (tid, lat) in enumerate(latencies.items())}
    write_dataset(path, trajs, splits or dict.fromkeys(latencies, "train"), {"name": "hand", "vehicle": "hand"})


def write_snapir_like_folder(root, leads: list[float], n: int = 120) -> None:
    """TrajectoryK/{DVL,GT}_trajectoryK.csv folders in the Snapir A-KIT layout (shared/data/snapir_akit),
    K = 1 … len(leads), each the hand-built vehicle with its DVL leading by leads[K-1] seconds."""
    from pathlib import Path

    r_earth = 6371000.0
    lat0, lon0 = 0.5733, 0.6090
    for k, lead in enumerate(leads, start=1):
        d = Path(root) / f"Trajectory{k}"
        d.mkdir(parents=True, exist_ok=True)
        rec = recording_arrays(lead, n, seed=k)
        t, tr, dv = rec["truth"]["time_s"], rec["truth"], rec["dvl"]
        pos, eul = tr["pos_ned_m"], tr["euler_rad"]
        v_ned = frames.apply(frames.quat_to_rotmat(tr["q_nb"]), tr["v_b_mps"])
        lat = lat0 + pos[:, 0] / r_earth
        lon = lon0 + pos[:, 1] / (r_earth * np.cos(lat0))
        gt = np.column_stack([t, lon, lat, -pos[:, 2], v_ned, eul])
        head = "Time [s],Longitude [rad],Latitude [rad],Altitude [m],V North [m/s],V East [m/s],V Down [m/s],Roll [rad],Pitch [rad],Yaw [rad]"
        np.savetxt(d / f"GT_trajectory{k}.csv", gt, delimiter=",", header=head, comments="", fmt="%.12g")
        np.savetxt(
            d / f"DVL_trajectory{k}.csv",
            np.column_stack([dv["time_s"], dv["velocity_body_mps"]]),
            delimiter=",",
            header="Time [s],DVL X [m/s],DVL Y [m/s],DVL Z [m/s]",
            comments="",
            fmt="%.12g",
        )
