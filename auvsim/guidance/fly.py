"""A world's vehicles flown through their missions with sensors on board: the one wiring of World,
controller and sensors that dataset generation (data/batches.py) and the stress harness
(stress/scenarios.py) share."""

from __future__ import annotations

import numpy as np

from auvsim.dynamics.simulate import run
from auvsim.dynamics.world import World
from auvsim.guidance.fleet import MissionController


def fly(
    world: World,
    missions: list,
    duration_s: float,
    sensors=(),
    control_every: int = 10,
    record_every: int = 1,
    origin_ne_m: np.ndarray | None = None,
    finish: bool = True,
):
    """Place each vehicle at its mission's start (offset by origin_ne_m [N, 2] NE m, if given), fly
    the missions for duration_s [s] with the fleet's autopilots every `control_every` steps, truth
    every `record_every` steps, and the sensors (sensors.common.Sensor) sampling at their own rates
    (dynamics.simulate.run). Returns the ground truth, or its recorder with finish=False."""
    MissionController.initial_state(world, missions, origin_ne_m=origin_ne_m)
    controller = MissionController(world, missions, control_every * world.dt)
    return run(
        world,
        duration_s,
        controller,
        control_every=control_every,
        record_every=record_every,
        sensors=sensors,
        finish=finish,
    )
