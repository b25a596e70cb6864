"""Open-loop validation maneuvers: `python -m auvsim.dynamics.validate VEHICLE [--rpm RPM]`.

Three runs from rest with the propeller commanded to RPM (default 1525 for
REMUS, else the vehicle's limit), simulated together in one batched world:
  straight run, 200 s                      -> steady_surge_mps, steady_roll_deg
  rudder +10 deg from t = 50 s, 300 s      -> steady_yaw_rate_degps, turning_diameter_m
  stern planes +5 deg from t = 50 s, 200 s -> steady_pitch_deg
Prints one JSON object. Steady values average the last 20 s of a run; the
turning diameter is a least-squares circle through the horizontal track of
the last 150 s, the yaw rate the slope of the unwrapped yaw over that span.
"""

from __future__ import annotations

import json
import sys

import numpy as np

from auvsim import console
from auvsim.dynamics.new_vehicle import vehicle_warnings
from auvsim.dynamics.simulate import run
from auvsim.dynamics.world import World
from auvsim.vehicles.loader import VehicleConfigError, load_vehicle


def fit_circle(x: np.ndarray, y: np.ndarray):
    """Algebraic (Kåsa) least-squares circle: returns (centre_x, centre_y, radius)."""
    A = np.column_stack([x, y, np.ones_like(x)])
    b = x * x + y * y
    c, *_ = np.linalg.lstsq(A, b, rcond=None)
    cx, cy = c[0] / 2, c[1] / 2
    return cx, cy, float(np.sqrt(c[2] + cx * cx + cy * cy))


def validation_runs(vehicle_name: str, rpm: float | None = None, dt: float = 0.01):
    """Simulate the three maneuvers; returns (figures dict, GroundTruth at 10 Hz)."""
    vehicle = load_vehicle(vehicle_name)
    if rpm is None:
        rpm = 1525.0 if vehicle.name == "remus100_fossen" else vehicle.max_rpm
    world = World(vehicle, n=3, dt=dt)
    rudder = np.deg2rad([0.0, 10.0, 0.0])
    stern = np.deg2rad([0.0, 0.0, 5.0])

    def controller(t, w):
        on = t >= 50.0 - 1e-9
        w.set_controls(np.where(on, rudder, 0.0), np.where(on, stern, 0.0), rpm)

    truth = run(world, 300.0, controller, control_every=1, record_every=10)
    t = truth.time_s
    u = truth.v_b_mps[:, :, 0]
    eul = np.rad2deg(truth.euler_rad)

    def last(span, t_end):
        return (t > t_end - span - 1e-9) & (t <= t_end + 1e-9)

    straight, turn = last(20, 200), last(150, 300)
    yaw = np.unwrap(truth.euler_rad[turn, 1, 2])
    yaw_rate = np.polyfit(t[turn], yaw, 1)[0]
    pn = truth.pos_ned_m[turn, 1]
    _, _, radius = fit_circle(pn[:, 0], pn[:, 1])
    figures = {
        "vehicle": vehicle.name,
        "rpm": float(rpm),
        "steady_surge_mps": float(u[straight, 0].mean()),
        "steady_roll_deg": float(eul[straight, 0, 0].mean()),
        "steady_yaw_rate_degps": float(np.rad2deg(yaw_rate)),
        "turning_diameter_m": 2 * radius,
        "steady_pitch_deg": float(eul[straight, 2, 1].mean()),
    }
    return figures, truth


def turning_diameter(vehicle_name, dt: float = 0.01) -> float:
    """Steady turning diameter [m] at full rudder and full propeller speed (the tightest circle the
    vehicle flies: 30 s straight, then 150 s at the fin limit, a circle fitted to the last 90 s)."""
    vehicle = load_vehicle(vehicle_name)
    world = World(vehicle, n=1, dt=dt)
    rudder = vehicle.fin_max_rad

    def controller(t, w):
        w.set_controls(np.array([rudder if t >= 30.0 - 1e-9 else 0.0]), np.zeros(1), vehicle.max_rpm)

    truth = run(world, 180.0, controller, control_every=10, record_every=10)
    late = truth.time_s >= 90.0
    pn = truth.pos_ned_m[late, 0]
    return 2 * fit_circle(pn[:, 0], pn[:, 1])[2]


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim validate", description=__doc__.splitlines()[0])
    ap.add_argument("vehicle", help="vehicle name in models_xml/, path to an MJCF file, or a vehicle folder")
    ap.add_argument("--rpm", type=float, default=None, help="propeller command [rpm]")
    args = ap.parse_args(argv)
    try:
        figures, _ = validation_runs(args.vehicle, args.rpm)
        figures["warnings"] = vehicle_warnings(load_vehicle(args.vehicle))
    except (VehicleConfigError, FileNotFoundError) as exc:
        return console.error("auvsim validate", exc)
    for w in figures["warnings"]:
        console.logger("validate").warning(f"warning: {w}")
    json.dump(figures, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
