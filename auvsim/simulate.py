"""Run a World forward under a controller and record ground truth.

`run(world, duration_s, controller, record_every)` steps the world, calls the
controller at its own rate, and records truth every `record_every` steps.
A controller is any callable(t_s, world) that sets world controls; the
mission runner in maneuvers.py is one.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from .truth import GroundTruth, TruthRecorder
from .world import World

Controller = Callable[[float, World], None]


def run(world: World, duration_s: float, controller: Controller | None = None,
        control_every: int = 10, record_every: int = 1) -> GroundTruth:
    """Simulate duration_s [s]; controller every `control_every` steps; truth every
    `record_every` steps (1 = the simulation rate). Raises SimulationDiverged."""
    if not np.isfinite(duration_s) or duration_s <= 0:
        raise ValueError(f"duration_s must be > 0, got {duration_s}")
    n_steps = int(round(duration_s / world.dt))
    if control_every < 1 or record_every < 1:
        raise ValueError("control_every and record_every must be >= 1")
    rec = TruthRecorder(n_steps // record_every + 1, world.n, world.vehicle.hydro["hydro_gravity"])
    for k in range(n_steps):
        if controller is not None and k % control_every == 0:
            controller(world.time, world)
        if k % record_every == 0:
            pos, q, *_ = world.kinematics()
            commands = world.controls
            world.step(capture=True)
            rec.record(pos, q, world.last_eval, commands)
        else:
            world.step()
    if n_steps % record_every == 0:
        if controller is not None:
            controller(world.time, world)
        pos, q, *_ = world.kinematics()
        rec.record(pos, q, world.evaluate(), world.controls)
    return rec.result()
