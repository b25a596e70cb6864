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
from auvsim.sensors.common import NO_TAP, Sensor

Controller = Callable[[float, World], None]


def run(
    world: World,
    duration_s: float,
    controller: Controller | None = None,
    control_every: int = 10,
    record_every: int = 1,
    sensors=(),
    compiled: bool | None = None,
    finish: bool = True,
) -> GroundTruth | TruthRecorder:
    """Simulate duration_s [s]; controller every `control_every` steps; truth every
    `record_every` steps (1 = the simulation rate); each sensor (dvl.DVL, imu.IMU,
    imu.DepthSensor) samples at its own steps and keeps its record (sensor.result()).
    compiled: step the runs of steps between the controller's and the Python sensors' steps
    in one compiled call each (World.advance; default: where the World can), recording truth
    and the tapped sensors (those whose `tap(world)` gives buffers: the IMU without increments,
    the depth sensor, the DVL) inside it; bit-identical to stepping in Python. Raises SimulationDiverged."""
    if not np.isfinite(duration_s) or duration_s <= 0:
        raise ValueError(f"duration_s must be > 0, got {duration_s}")
    n_steps = int(round(duration_s / world.dt))
    if control_every < 1 or record_every < 1:
        raise ValueError("control_every and record_every must be >= 1")
    for s in sensors:
        if not isinstance(s, Sensor):
            raise TypeError(f"sensor {s!r}: not an auvsim.sensors.common.Sensor (steps, sample, tap, result)")
    if compiled is None:
        compiled = world.can_advance
    rec = TruthRecorder(n_steps // record_every + 1, world.n, world.vehicle.hydro["hydro_gravity"], world.seabed)
    due = np.zeros(n_steps + 1, bool)
    due[::record_every] = True
    sensor_steps = []
    for s in sensors:
        ks = s.steps(world.dt, n_steps)
        ks = ks[ks <= n_steps]
        sensor_steps.append((ks, set(int(k) for k in ks)))
        due[ks] = True
    with world.stepping():
        if compiled:
            _compiled_loop(world, n_steps, controller, control_every, record_every, sensors, sensor_steps, due, rec)
        else:
            _loop(
                world, 0, n_steps + 1, n_steps, controller, control_every, record_every, sensors, sensor_steps, due, rec
            )
    return rec.result() if finish else rec


def _loop(world, k0, k1, n_steps, controller, control_every, record_every, sensors, sensor_steps, due, rec):
    """Steps k0..k1-1 in Python, one World.step each."""
    for k in range(k0, k1):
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
            for s, (_, ks) in zip(sensors, sensor_steps):
                if k in ks:
                    s.sample(k, world, ev, pos, q)
        elif k < n_steps:
            world.step()


def _rows(n_steps: int, steps: np.ndarray) -> np.ndarray:
    """[n_steps + 1]: the row of each step among `steps` (sorted), -1 where it is not one."""
    rows = np.full(n_steps + 1, -1, np.int64)
    rows[steps] = np.arange(len(steps))
    return rows


def _compiled_loop(world, n_steps, controller, control_every, record_every, sensors, sensor_steps, due, rec):
    """Like _loop, with the runs of steps where no Python has to run done by World.advance: Python
    runs at the controller's steps, at the steps of the sensors that are not tapped, and at the
    last step (an evaluation, no step)."""
    truth_rows = _rows(n_steps, np.arange(0, n_steps + 1, record_every))
    tapped, taps, tap_rows = [], [], []
    python = np.zeros(n_steps + 1, bool)
    python[n_steps] = True
    for s, (ks, _) in zip(sensors, sensor_steps):
        tap = s.tap(world)
        if tap is not None and len(tap[0]) >= len(ks):
            tapped.append(s)
            taps.append(tap)
            tap_rows.append(_rows(n_steps, ks))
        else:
            python[ks] = True
    if not taps:  # numba needs one tap's type; this one is never written
        taps, tap_rows = [NO_TAP], [np.full(n_steps + 1, -1, np.int64)]
    taps, tap_rows = tuple(taps), np.array(tap_rows)
    truth_count, tap_count = np.cumsum(truth_rows >= 0), np.cumsum(tap_rows >= 0, axis=1)  # rows up to k
    control = np.zeros(n_steps + 1, bool)
    if controller is not None:
        control[::control_every] = True
    stops = np.flatnonzero(python | control)  # where each compiled run ends
    advance = world.advancer(truth_rows, rec.rows(), tap_rows, taps)  # the rows checked once
    k = 0
    while k <= n_steps:
        if python[k]:
            _loop(world, k, k + 1, n_steps, controller, control_every, record_every, sensors, sensor_steps, due, rec)
            k += 1
            continue
        if control[k]:
            controller(world.time, world)
        stop = int(stops[np.searchsorted(stops, k, side="right")])
        advance(k, stop)
        rec.filled(int(truth_count[stop - 1]))
        for m, s in enumerate(tapped):
            s.tapped(int(tap_count[m, stop - 1]))
        k = stop
