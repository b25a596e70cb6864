"""The trajectories of a dataset and their simulation in batches.

plan() derives every trajectory from the dataset seed: trajectory j draws all its randomness
(mission, current, waves, start point, DVL errors, sensor noise) from SeedSequence(seed,
spawn_key=(j, ...)), and vehicles in a batch never interact, so a trajectory's arrays do not
depend on the batch it is simulated in, the number of workers or the executor. run_batch()
simulates a batch in one World; RanBatch.finish() turns it into each trajectory's records
{group: {name: array}} (the sensors draw their noise then). The seabed is one per dataset
(seeded by the dataset seed); trajectories start at different places on it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from auvsim.data.config import DatasetConfig, draw_dvl_errors
from auvsim.dynamics.world import SimulationDiverged, World
from auvsim.environment.current import CurrentConfig
from auvsim.environment.seabed import Seabed
from auvsim.environment.waves import WaveConfig
from auvsim.guidance.fly import fly
from auvsim.guidance.maneuvers import random_mission
from auvsim.rng import PLAN_STREAMS, SPLIT_STREAM
from auvsim.sensors.dvl import DVL
from auvsim.sensors.imu import IMU, DepthSensor


@dataclasses.dataclass(frozen=True)
class TrajectorySpec:
    """Everything that defines trajectory `index` (picklable, derived from the dataset seed)."""

    index: int
    split: str
    mission: dict
    current: CurrentConfig
    origin_ne_m: tuple
    seed_entropy: int
    waves: WaveConfig = WaveConfig()
    dvl_errors: dict = dataclasses.field(default_factory=dict)  # drawn DVL error terms (config ranges)


def _ss(seed: int, *key: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(seed, spawn_key=key)


def assign_splits(n: int, fractions: dict, seed: int) -> list[str]:
    """Split labels for n trajectories: a seeded permutation cut by the fractions."""
    order = np.random.default_rng(_ss(seed, SPLIT_STREAM)).permutation(n)
    n_train = int(round(n * fractions["train"]))
    n_val = int(round(n * fractions["val"]))
    labels = np.empty(n, dtype=object)
    labels[order[:n_train]] = "train"
    labels[order[n_train : n_train + n_val]] = "val"
    labels[order[n_train + n_val :]] = "test"
    return list(labels)


def plan(cfg: DatasetConfig) -> list[TrajectorySpec]:
    """The trajectories of a checked configuration, in index order."""
    ds, ms, cur, wv = cfg.dataset, cfg.mission, cfg.current, cfg.waves
    seed = ds.seed
    splits = assign_splits(ds.trajectories, ds.split, seed)
    half = cfg.seabed.size_m / 2
    reach = ms.speed_mps[1] * ds.duration_s + 50.0
    box = max(0.0, half - reach)
    specs = []
    for j in range(ds.trajectories):
        rng = np.random.default_rng(_ss(seed, j, PLAN_STREAMS["mission"]))
        mission_seed = int(rng.integers(2**31))  # drawn either way: the streams below do not depend on it
        if ms.missions:
            mission = ms.missions[j % len(ms.missions)]
        else:
            mission = random_mission(
                mission_seed,
                ds.duration_s,
                speed_range=ms.speed_mps,
                depth_range=ms.depth_m,
                kinds=ms.maneuvers,
                segment_s=ms.segment_s,
            )
        current = CurrentConfig(
            speed_mps=float(rng.uniform(*cur.speed_mps)),
            direction_deg=float(rng.uniform(0, 360)),
            sigma_mps=cur.sigma_mps,
            tau_s=cur.tau_s,
        )
        origin = tuple(float(x) for x in rng.uniform(-box, box, 2))
        wrng = np.random.default_rng(
            _ss(seed, j, PLAN_STREAMS["wave_config"])
        )  # own stream: calm presets keep their draws
        waves = WaveConfig(
            significant_height_m=float(wrng.uniform(*wv.significant_height_m)),
            peak_period_s=float(wrng.uniform(*wv.peak_period_s)),
            direction_deg=float(wrng.uniform(0, 360)),
            spread_deg=wv.spread_deg,
            components=wv.components,
        )
        erng = np.random.default_rng(_ss(seed, j, PLAN_STREAMS["dvl_errors"]))
        errors = draw_dvl_errors(cfg.dvl.error_ranges, erng, ds.dt_s)
        specs.append(TrajectorySpec(j, splits[j], mission, current, origin, seed, waves, errors))
    return specs


def simulate_batch(cfg: DatasetConfig, specs: list[TrajectorySpec]) -> list[tuple[int, dict]]:
    """Simulate trajectories together in one world; returns (index, {group: {name: array}})."""
    return run_batch(cfg, specs).finish()


@dataclasses.dataclass
class RanBatch:
    """A simulated batch before its records are computed: the ground-truth recorder and the sensors
    hold their raw samples (finish() turns them into arrays; the DVL still ray-casts into the
    batch's world then)."""

    specs: list
    truth: object  # dynamics.truth.TruthRecorder
    dvl: DVL
    imu: IMU
    depth: DepthSensor

    def finish(self) -> list[tuple[int, dict]]:
        """The batch's records per trajectory, in order: (index, {group: {name: array}}); once per
        batch (the sensors draw their noise here). A trajectory's arrays are views of the batch's."""
        truth = self.truth.result()
        imu_all = self.imu.result()
        imu_rec = {k: v for k, v in imu_all.items() if not k.startswith("true_")}  # truth/ has them at CO
        records = {"dvl": self.dvl.result(), "imu": imu_rec, "depth": self.depth.result()}
        out = []
        for i, s in enumerate(self.specs):
            groups = {"truth": {"time_s": truth.time_s, **{k: v[:, i] for k, v in truth.arrays.items()}}}
            for g, rec in records.items():
                groups[g] = {
                    k: (v if k == "time_s" or (k == "measured_at_s" and v.ndim == 1) else v[:, i])
                    for k, v in rec.items()
                }
            out.append((s.index, groups))
        return out


def vehicle_seeds(specs: list[TrajectorySpec]) -> list[np.random.SeedSequence]:
    """Each trajectory's vehicle stream (its current, waves and sensor noise)."""
    return [_ss(s.seed_entropy, s.index, PLAN_STREAMS["vehicle"]) for s in specs]


def batch_world(cfg: DatasetConfig, specs: list[TrajectorySpec]) -> World:
    """The World a batch is simulated in: its vehicles, currents and waves, the dataset's seabed."""
    ds = cfg.dataset
    seeds = vehicle_seeds(specs)
    return World(
        ds.vehicle,
        n=len(specs),
        dt=ds.dt_s,
        currents=[s.current for s in specs],
        current_seed=seeds,
        seabed=Seabed.shared(cfg.seabed),  # the same for every batch
        waves=[s.waves for s in specs],
        wave_seed=seeds,
    )


def run_batch(cfg: DatasetConfig, specs: list[TrajectorySpec]) -> RanBatch:
    """The simulation of a batch (simulate_batch without finishing it)."""
    ds = cfg.dataset
    seeds = vehicle_seeds(specs)
    world = batch_world(cfg, specs)
    missions = [s.mission for s in specs]
    dvl = DVL(cfg.dvl.config, seeds, per_vehicle=[s.dvl_errors for s in specs], latency_range_s=cfg.dvl.latency_range_s)
    imu = IMU(cfg.imu, seeds, gravity=world.vehicle.hydro["hydro_gravity"])
    depth = DepthSensor(cfg.depth, seeds)
    try:
        truth = fly(
            world,
            missions,
            ds.duration_s,
            sensors=[dvl, imu, depth],
            control_every=ds.control_every,
            record_every=ds.record_every,
            origin_ne_m=np.array([s.origin_ne_m for s in specs]),
            finish=False,
        )
    except SimulationDiverged as exc:  # name the trajectory, not its place in the batch
        label = f"trajectory {specs[exc.vehicle].index:06d} (seed {ds.seed})"
        raise SimulationDiverged(exc.vehicle, exc.detail, label) from None
    return RanBatch(list(specs), truth, dvl, imu, depth)
