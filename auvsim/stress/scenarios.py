"""Stress scenarios: the missions, seabeds and DVLs of a grid, planned and simulated.

Each maneuver × current × seabed is simulated once (seeded); every DVL
condition × noise level on that seabed is a separate DVL on the same motion
with the same noise streams, so conditions compare paired.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np

from auvsim.data.labels import LABELS
from auvsim.dynamics.world import World
from auvsim.environment.current import CurrentConfig
from auvsim.environment.seabed import SeabedConfig
from auvsim.guidance.fly import fly
from auvsim.rng import vehicle_seeds
from auvsim.sensors.dvl import DVL, BurstLoss, DVLConfig, Outage
from auvsim.stress.grid import Condition, GridError, condition

DEPTH_M = 15.0
#: autopilot period and truth recording period of a stress simulation [s]
CONTROL_S, RECORD_S = 0.1, 1.0


def mission(kind: str, duration: float, heading_deg: float, grid: dict | None = None) -> dict:
    """A mission for scenario `kind`: a maneuver of the library repeated over `duration` [s]
    (heading_change ±90° alternately, dive alternating with a climb back, speed_change between
    1.2 and 2.5 m/s), or the grid's own [missions.NAME] flown from `heading_deg`."""
    if grid is not None and kind in grid.get("missions", {}):
        m = copy.deepcopy(grid["missions"][kind])
        m.setdefault("start", {})["heading_deg"] = heading_deg
        m.setdefault("name", kind)
        return m
    start = {"speed_mps": 2.0, "depth_m": DEPTH_M, "heading_deg": heading_deg}
    if kind == "straight":
        segs = [{"type": "straight", "duration_s": duration}]
    elif kind == "heading_change":
        n = int(duration // 50)
        segs = [{"type": "heading_change", "delta_deg": 90.0 * (-1) ** k, "duration_s": duration / n} for k in range(n)]
    elif kind == "zigzag":
        segs = [{"type": "zigzag", "rudder_deg": 20.0, "switch_deg": 20.0, "duration_s": duration}]
    elif kind == "figure_eight":
        segs = [{"type": "figure_eight", "rudder_deg": 15.0, "duration_s": duration}]
    elif kind == "dive":
        n = int(duration // 75)
        segs = [
            {
                "type": "dive" if k % 2 == 0 else "climb",
                "depth_m": DEPTH_M + 10.0 * ((k + 1) % 2),
                "duration_s": duration / n,
            }
            for k in range(n)
        ]
    elif kind == "speed_change":
        n = int(duration // 60)
        segs = [
            {"type": "speed_change", "speed_mps": 1.2 if k % 2 == 0 else 2.5, "duration_s": duration / n}
            for k in range(n)
        ]
    else:
        raise GridError(f"unknown maneuver {kind!r}")
    return {"name": kind, "start": start, "segments": segs}


def dvl_for(cond: Condition, noise: float, grid: dict) -> DVLConfig:
    """The DVL of one condition at one noise level (horizontal, m/s)."""
    outages = []
    if cond.lost_beams:
        outages.append(Outage(0.0, float(grid["duration_s"]), tuple(cond.lost_beams)))
    if cond.outage_s is not None:
        outages.append(Outage(cond.outage_start_s, cond.outage_start_s + cond.outage_s, cond.outage_beams))
    cfg = DVLConfig(horizontal_noise_mps=noise)
    if outages:
        cfg = dataclasses.replace(cfg, outages=tuple(outages))
    if cond.loss_probability:
        cfg = dataclasses.replace(cfg, loss_probability=cond.loss_probability)
    if cond.burst:
        cfg = dataclasses.replace(cfg, burst=BurstLoss(p_good_to_bad=cond.burst[0], p_bad_to_good=cond.burst[1]))
    return cfg


def seabed_for(key: str) -> SeabedConfig:
    """The seabed of a condition: "deep" puts a rough bottom (1.5 m RMS) at 0.99 × 90 m × cos 30° below
    the cruise depth, so the lock comes and goes with the relief and the attitude; "canyon" a steep
    canyon; "nominal" a rough bottom at 60 m."""
    if key == "deep":
        return SeabedConfig(
            kind="rough", depth_m=float(DEPTH_M + 0.99 * 90.0 * np.cos(np.radians(30))), size_m=3000, roughness_m=1.5
        )
    if key == "canyon":
        return SeabedConfig(
            kind="canyon",
            depth_m=45.0,
            size_m=3000,
            seed=3,
            canyon_depth_m=30.0,
            canyon_width_m=60.0,
            canyon_wall_m=12.0,
        )
    return SeabedConfig(kind="rough", depth_m=60.0, size_m=3000, roughness_m=1.0)


def plan_simulations(grid: dict) -> list[dict]:
    """One entry per simulation: maneuver, current, seabed, and its DVLs (condition name, noise)."""
    noises, currents = list(grid["noise_mps"]), list(grid["currents_mps"])
    nominal_noise = 0.02 if 0.02 in noises else noises[0]
    full = bool(grid["full_grid"])
    sims = {}
    for m in grid["maneuvers"]:
        for ci, cur in enumerate(currents):
            for name in grid["conditions"]:
                for noise in noises:
                    if not full and (noise != nominal_noise or ci > 0) and name != "nominal":
                        continue
                    if not full and noise != nominal_noise and ci > 0:
                        continue
                    key = condition(grid, name).seabed
                    sims.setdefault(
                        (m, cur, key), {"maneuver": m, "current": cur, "seabed": seabed_for(key), "dvls": []}
                    )["dvls"].append((name, noise))
    return list(sims.values())


def simulate(grid: dict, sim: dict, index: int) -> list[dict]:
    """Run one simulation; returns one record per (DVL, vehicle) with the DVL arrays."""
    n = int(grid["vehicles_per_scenario"])
    dur = float(grid["duration_s"])
    ss = np.random.SeedSequence(int(grid["seed"]), spawn_key=(index,))
    seeds = vehicle_seeds(ss, n)
    headings = np.random.default_rng(ss).uniform(-180, 180, n)
    missions = [mission(sim["maneuver"], dur, float(h), grid) for h in headings]
    cur = [
        CurrentConfig(speed_mps=sim["current"], direction_deg=float(d), sigma_mps=0.0)
        for d in np.random.default_rng(np.random.SeedSequence(ss.entropy, spawn_key=(index, 1))).uniform(0, 360, n)
    ]
    world = World(grid["vehicle"], n=n, currents=cur, current_seed=seeds, seabed=sim["seabed"])
    control_every, record_every = round(CONTROL_S / world.dt), round(RECORD_S / world.dt)
    if abs(control_every * world.dt - CONTROL_S) > 1e-9 or abs(record_every * world.dt - RECORD_S) > 1e-9:
        raise GridError(
            f"the simulation step {world.dt} s must divide the control period {CONTROL_S} s "
            f"and the record period {RECORD_S} s"
        )
    dvls = [DVL(dvl_for(condition(grid, c), s, grid), seeds) for c, s in sim["dvls"]]
    fly(world, missions, dur, sensors=dvls, control_every=control_every, record_every=record_every)
    label = LABELS[grid["label"]]
    out = []
    for (cond, noise), dvl in zip(sim["dvls"], dvls):
        r = dvl.result()
        for i in range(n):
            out.append(
                {
                    "maneuver": sim["maneuver"],
                    "condition": cond,
                    "noise_mps": noise,
                    "current_mps": sim["current"],
                    "vehicle": i,
                    "time_s": r["time_s"],
                    "v_body": r["velocity_body_mps"][:, i],
                    "valid": r["bottom_lock"][:, i].astype(bool),
                    "label": r[label][:, i],
                }
            )
    return out


def scenario_name(rec) -> str:
    return f"{rec['maneuver']}/{rec['condition']}/noise{rec['noise_mps']:g}/current{rec['current_mps']:g}"
