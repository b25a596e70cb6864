"""The embedded default mission, simulated and plotted: a picture of the vehicle model at work.

    python -m auvsim.pictures.mission_plot --out out/demo [--vehicle snapir_a18d] [--seed 0]

The default mission is a Snapir-like 400 s survey: a lawnmower, a 10/10
zigzag, a dive and a speed change, with a slowly varying current. Writes
OUT/trajectory.png and OUT/summary.json (and prints the summary).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from auvsim import console, jsonio
from auvsim.dynamics.simulate import run
from auvsim.dynamics.world import World
from auvsim.environment.current import CurrentConfig
from auvsim.guidance.fleet import MissionController
from auvsim.guidance.maneuvers import mission_duration, validate_mission

DEFAULT_MISSION = {
    "name": "demo-survey",
    "start": {"speed_mps": 1.8, "depth_m": 15.0, "heading_deg": 0.0},
    "segments": [
        {"type": "lawnmower", "leg_s": 40.0, "turn_rate_degps": 2.0, "duration_s": 200.0},
        {"type": "zigzag", "rudder_deg": 10.0, "switch_deg": 10.0, "duration_s": 80.0},
        {"type": "dive", "depth_m": 30.0, "duration_s": 60.0},
        {"type": "speed_change", "speed_mps": 2.5, "duration_s": 60.0},
    ],
}


def summarize(truth, wall_s: float, vehicle: str, mission: dict) -> dict:
    """Figures of one vehicle's run (vehicle 0): ranges and accelerations in body FRD."""
    u = truth.v_b_mps[:, 0, 0]
    r = truth.w_b_radps[:, 0, 2]
    z = truth.pos_ned_m[:, 0, 2]
    return {
        "vehicle": vehicle,
        "mission": mission["name"],
        "simulated_s": float(truth.time_s[-1]),
        "samples": int(len(truth.time_s)),
        "wall_s": round(wall_s, 3),
        "realtime_factor": round(float(truth.time_s[-1]) / wall_s, 1),
        "surge_mps": {"min": float(u.min()), "max": float(u.max())},
        "depth_m": {"min": float(z.min()), "max": float(z.max())},
        "yaw_rate_degps_abs_max": float(np.rad2deg(np.abs(r).max())),
        "vdot_b_std_mps2": truth.vdot_b_mps2[:, 0].std(axis=0).round(5).tolist(),
        "a_inertial_b_std_mps2": truth.a_inertial_b_mps2[:, 0].std(axis=0).round(5).tolist(),
    }


def plot(truth, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = truth.time_s
    fig, ax = plt.subplots(2, 3, figsize=(15, 8))
    p = truth.pos_ned_m[:, 0]
    ax[0, 0].plot(p[:, 1], p[:, 0])
    ax[0, 0].set(xlabel="east [m]", ylabel="north [m]", title="track (NED)", aspect="equal")
    ax[0, 1].plot(t, p[:, 2])
    ax[0, 1].invert_yaxis()
    ax[0, 1].set(xlabel="t [s]", ylabel="depth [m]", title="depth")
    ax[0, 2].plot(t, truth.v_b_mps[:, 0])
    ax[0, 2].legend(["u", "v", "w"])
    ax[0, 2].set(xlabel="t [s]", ylabel="m/s", title="velocity over ground, body FRD")
    ax[1, 0].plot(t, truth.vdot_b_mps2[:, 0])
    ax[1, 0].legend(["x", "y", "z"])
    ax[1, 0].set(xlabel="t [s]", ylabel="m/s²", title="d/dt v_b (body FRD)")
    ax[1, 1].plot(t, truth.a_inertial_b_mps2[:, 0])
    ax[1, 1].legend(["x", "y", "z"])
    ax[1, 1].set(xlabel="t [s]", ylabel="m/s²", title="inertial acceleration in body FRD")
    act = truth.actuators[:, 0]
    ax[1, 2].plot(t, np.rad2deg(act[:, :2]))
    ax[1, 2].set(xlabel="t [s]", ylabel="deg", title="rudder / stern planes")
    ax[1, 2].legend(["rudder", "stern planes"])
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv=None) -> int:
    ap = console.parser(prog="python -m auvsim.pictures.mission_plot", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/demo", help="output folder")
    ap.add_argument("--vehicle", default="snapir_a18d")
    ap.add_argument("--seed", type=int, default=0, help="seed of the ocean current")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    mission = validate_mission(DEFAULT_MISSION)
    world = World(args.vehicle, n=1, currents=CurrentConfig(0.2, 120.0, 0.05, 300.0), current_seed=args.seed)
    MissionController.initial_state(world, [mission])
    t0 = time.perf_counter()
    truth = run(
        world, mission_duration(mission), MissionController(world, [mission], 0.1), control_every=10, record_every=1
    )
    wall = time.perf_counter() - t0
    summary = summarize(truth, wall, args.vehicle, mission)
    plot(truth, out / "trajectory.png", f"{args.vehicle}: {mission['name']}")
    (out / "summary.json").write_text(jsonio.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))
    print(f"wrote {out / 'trajectory.png'} and {out / 'summary.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
