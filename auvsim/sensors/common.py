"""Common machinery of the sensor models: the Sensor interface, scheduling on the simulation grid
and config checks.

A sensor samples the simulation at its own rate. `run()` asks each sensor for
the simulation steps it needs (`steps(dt, n_steps)`), captures the dynamics
there and hands it the state (`sample`), or lets the compiled stepper fill the
buffers the sensor gives it (`tap`). Sensors keep their own records;
`result()` returns them as arrays.
"""

from __future__ import annotations

import abc
import math
from collections import namedtuple

import numpy as np

#: An evaluation tap: the buffers the compiled stepper (dynamics/stepper.advance) fills with the
#: dynamics at a sensor's steps, row k for the k-th of them. time [K] s; pos_ned [K, N, 3] m (before
#: the step); nu_dot [K, N, 6] (v̇_b m/s², ω̇_b rad/s², body FRD); v_b [K, N, 3] m/s and w_b [K, N, 3]
#: rad/s (body FRD); down [K, N, 3] (C_nb's third row: NED down in body axes); C_nb [K, N, 3, 3].
#: A field the sensor does not need is an empty array of the same rank (NO_FIELD ...), not written.
Tap = namedtuple("Tap", "time pos_ned nu_dot v_b w_b down C_nb")
#: a field a tap does not keep, by rank
NO_FIELD = np.zeros((0, 0, 3))
NO_FIELD_6 = np.zeros((0, 0, 6))
NO_FIELD_33 = np.zeros((0, 0, 3, 3))
#: the tap of a run without a tapped sensor (numba needs one tap's type; no row of it is written)
NO_TAP = Tap(np.zeros(0), NO_FIELD, NO_FIELD_6, NO_FIELD, NO_FIELD, NO_FIELD, NO_FIELD_33)


class SensorConfigError(ValueError):
    """An impossible sensor configuration; the message names the field."""


class Sensor(abc.ABC):
    """A sensor on each of a world's N vehicles, as dynamics.simulate.run drives it:

    steps(dt, n_steps)  the simulation steps it samples at (sorted, within 0..n_steps)
    sample(k, world, ev, pos_ned, q_nb)  one sample at step k in Python: ev is the world's
        evaluation there (accelerations, fluid velocity; World.last_eval), pos_ned [N, 3] m, q_nb [N, 4]
    tap(world)  a Tap: buffers the compiled stepper (World.advance) fills at those steps instead,
        or None (then sample() is called)
    tapped(k)  rows 0..k-1 of the tapped buffers are written
    result()  its record {name: array} (frames and units in each sensor's FIELDS), made once at
        the end: the noise is drawn then, each vehicle from its own stream
    """

    @abc.abstractmethod
    def steps(self, dt: float, n_steps: int) -> np.ndarray: ...

    @abc.abstractmethod
    def sample(self, k: int, world, ev, pos_ned, q_nb) -> None: ...

    def tap(self, world):
        return None

    def tapped(self, k: int) -> None:
        pass

    @abc.abstractmethod
    def result(self) -> dict: ...


def check_number(value, field: str, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False) -> float:
    """A finite number within [lo, hi] (open ends where asked), else SensorConfigError naming field."""
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.floating, np.integer))
        or not math.isfinite(value)
    ):
        raise SensorConfigError(f"{field}: expected a finite number, got {value!r}")
    if (value < lo or (lo_open and value == lo)) or (value > hi or (hi_open and value == hi)):
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise SensorConfigError(f"{field}: {value} is outside {lb}{lo}, {hi}{rb}")
    return float(value)


def steps_on_grid(times_s: np.ndarray, dt: float, field: str) -> np.ndarray:
    """Simulation step indices for sample times [s]; they must lie on the dt grid."""
    k = np.round(np.asarray(times_s) / dt).astype(np.int64)
    if np.any(np.abs(k * dt - times_s) > 1e-6 * dt + 1e-12):
        raise SensorConfigError(f"{field}: sample times must be multiples of the simulation step {dt} s")
    return k


def periodic_steps(rate_hz: float, dt: float, n_steps: int, field: str, offset_s: float = 0.0) -> np.ndarray:
    """Steps of a sensor sampling at rate_hz, starting at offset_s, within n_steps."""
    period = 1.0 / rate_hz
    ratio = period / dt
    if abs(ratio - round(ratio)) > 1e-6:
        raise SensorConfigError(f"{field}: 1/rate = {period} s must be a multiple of the simulation step {dt} s")
    t = np.arange(offset_s, n_steps * dt + 1e-9, period)
    return steps_on_grid(t, dt, field)
