"""Run a World forward under a controller and record ground truth.

`run(world, duration_s, controller, record_every)` steps the world, calls the
controller at its own rate, and records truth every `record_every` steps.
A controller is any callable(t_s, world) that sets world controls; the
mission runner in maneuvers.py is one.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from auvsim.dynamics.truth import GroundTruth, TruthRecorder
from auvsim.dynamics.world import World

Controller = Callable[[float, World], None]


def run(
    world: World,
    duration_s: float,
    controller: Controller | None = None,
    control_every: int = 10,
    record_every: int = 1,
    sensors=(),
) -> GroundTruth:
    """Simulate duration_s [s]; controller every `control_every` steps; truth every
    `record_every` steps (1 = the simulation rate); each sensor (dvl.DVL, imu.IMU,
    imu.DepthSensor) samples at its own steps and keeps its record (sensor.result()).
    Raises SimulationDiverged."""
    if not np.isfinite(duration_s) or duration_s <= 0:
        raise ValueError(f"duration_s must be > 0, got {duration_s}")
    n_steps = int(round(duration_s / world.dt))
    if control_every < 1 or record_every < 1:
        raise ValueError("control_every and record_every must be >= 1")
    rec = TruthRecorder(n_steps // record_every + 1, world.n, world.vehicle.hydro["hydro_gravity"], world.seabed)
    due = np.zeros(n_steps + 1, bool)
    due[::record_every] = True
    sensor_steps = []
    for s in sensors:
        ks = s.steps(world.dt, n_steps)
        ks = ks[ks <= n_steps]
        sensor_steps.append(set(int(k) for k in ks))
        due[ks] = True
    with world.stepping():
        _loop(world, n_steps, controller, control_every, record_every, sensors, sensor_steps, due, rec)
    return rec.result()


def _loop(world, n_steps, controller, control_every, record_every, sensors, sensor_steps, due, rec):
    for k in range(n_steps + 1):
        if controller is not None and k % control_every == 0:
            controller(world.time, world)
        if due[k]:
            pos, q = world.pose()
            commands = world.controls
            if k < n_steps:
                world.step(capture=True)
                ev = world.last_eval
            else:
                ev = world.evaluate()
            if k % record_every == 0:
                rec.record(pos, q, ev, commands)
            for s, ks in zip(sensors, sensor_steps):
                if k in ks:
                    s.sample(k, world, ev, pos, q)
        elif k < n_steps:
            world.step()
