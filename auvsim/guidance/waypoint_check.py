"""Waypoint missions checked against the vehicle and against what it flew (`auvsim generate --mission`).

Before the run, `leg_warnings` names every leg and turn tighter than the vehicle's turning circle
(diameter D_t, dynamics.validate.turning_diameter): a turn through θ at a waypoint needs a
tangent length (D_t / 2) tan(θ / 2) of leg on either side to be flown on a circle of that
diameter; a leg shorter than that, or shorter than D_t, is flown off the line, and a reversal
(θ near 180°) overshoots by about D_t. After the run, `closest_approaches` gives per waypoint the
closest horizontal distance to it of the track flown during its segment. Positions NED
north/east [m]; waypoints are
relative to where the mission starts (the trajectory's origin_ne_m).
"""

from __future__ import annotations

import math

import numpy as np


def waypoint_segments(mission: dict) -> list[tuple[int, np.ndarray, float, tuple]]:
    """(segment index, points [K, 2] relative to the start, radius_m, (start, end) [s] of the segment
    in mission time: each segment after the previous one's duration_s; the last holds to the end) of
    each waypoints segment."""
    out, t = [], 0.0
    segments = mission.get("segments", [])
    for k, s in enumerate(segments):
        end = t + float(s.get("duration_s", math.inf)) if k < len(segments) - 1 else math.inf
        if s.get("type") == "waypoints":
            out.append((k, np.asarray(s["points"], float).reshape(-1, 2), float(s.get("radius_m", 5.0)), (t, end)))
        t = end
    return out


def leg_warnings(mission: dict, turning_diameter_m: float, name: str = "mission") -> list[str]:
    """The legs and turns of the mission's waypoint segments tighter than the turning circle."""
    out = []
    radius = turning_diameter_m / 2
    for k, pts, _, _ in waypoint_segments(mission):
        legs = np.diff(pts, axis=0)
        lengths = np.hypot(legs[:, 0], legs[:, 1])
        for i, L in enumerate(lengths):
            if L < turning_diameter_m:
                out.append(
                    f"{name} segment {k}: the leg from point {i} to {i + 1} is {L:.0f} m, shorter than the "
                    f"vehicle's turning diameter {turning_diameter_m:.0f} m"
                )
        for i in range(1, len(pts) - 1):
            a, b = legs[i - 1], legs[i]
            if lengths[i - 1] == 0 or lengths[i] == 0:
                continue
            cos = float(np.dot(a, b) / (lengths[i - 1] * lengths[i]))
            theta = math.acos(max(-1.0, min(1.0, cos)))
            if theta > math.radians(170):
                out.append(
                    f"{name} segment {k}: point {i} reverses the path ({math.degrees(theta):.0f} deg): the vehicle "
                    f"overshoots it by about its turning diameter {turning_diameter_m:.0f} m"
                )
                continue
            need = radius * math.tan(theta / 2)
            short = min(lengths[i - 1], lengths[i])
            if need > short:
                out.append(
                    f"{name} segment {k}: the {math.degrees(theta):.0f} deg turn at point {i} needs {need:.0f} m of leg "
                    f"on each side at the turning diameter {turning_diameter_m:.0f} m; the shorter leg is {short:.0f} m"
                )
    return out


def closest_approaches(mission: dict, track_ne: np.ndarray, time_s: np.ndarray, origin_ne: np.ndarray) -> list[dict]:
    """Per waypoint: its position, the closest horizontal distance to it of the track flown during its
    segment and whether that is within the segment's radius_m. track_ne [K, 2+] NED [m], time_s [K]."""
    out = []
    track, t = np.asarray(track_ne, float)[:, :2], np.asarray(time_s, float)
    for k, pts, radius, (t0, t1) in waypoint_segments(mission):
        during = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
        for i, p in enumerate(pts + np.asarray(origin_ne, float)):
            d = float(np.min(np.hypot(track[during, 0] - p[0], track[during, 1] - p[1]))) if during.any() else math.nan
            out.append(
                {"segment": k, "point": i, "north_m": float(p[0]), "east_m": float(p[1]), "closest_m": round(d, 2),
                 "reached": bool(d <= radius), "radius_m": radius}
            )  # fmt: skip
    return out
