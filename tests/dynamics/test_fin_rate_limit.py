"""Fin servo slew-rate limit (hydro_fin_rate_max_degps) against its closed form.

A step command U to a fin with rate limit ρ and lag τ: the input ramps u(t) = min(ρt, U), and
the first-order lag x' = (u − x)/τ gives x = ρ(t − τ(1 − e^{−t/τ})) up to T1 = U/ρ, then
x = U + (x(T1) − U) e^{−(t − T1)/τ}."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvsim.dynamics.reference import integrate_reference
from auvsim.dynamics.world import World
from auvsim.vehicles.loader import MODELS_DIR, load_vehicle

RATE_DEGPS = 10.0
STEP_DEG = 12.0  # below the REMUS fin limit (15 deg)


def _limited_vehicle(tmp_path):
    text = (MODELS_DIR / "remus100_fossen" / "remus100_fossen.xml").read_text()
    text = text.replace(
        '<numeric name="hydro_fin_max_deg"',
        f'<numeric name="hydro_fin_rate_max_degps" data="{RATE_DEGPS}"/><numeric name="hydro_fin_max_deg"',
        1,
    )
    p = tmp_path / "remus_rate_limited.xml"
    p.write_text(text)
    return load_vehicle(p)


def closed_form_deg(t, tau):
    T1 = STEP_DEG / RATE_DEGPS
    x1 = RATE_DEGPS * (T1 - tau * (1 - math.exp(-T1 / tau)))
    return np.where(
        t <= T1, RATE_DEGPS * (t - tau * (1 - np.exp(-t / tau))), STEP_DEG + (x1 - STEP_DEG) * np.exp(-(t - T1) / tau)
    )


def test_world_fin_follows_the_rate_limited_closed_form(tmp_path):
    veh = _limited_vehicle(tmp_path)
    tau = veh.hydro["hydro_fin_time_constant"]
    w = World(veh, n=2, dt=0.01, hydro=False)
    w.set_controls([math.radians(STEP_DEG), -math.radians(STEP_DEG)], 0.0, 0.0)
    t, x = [], []
    for k in range(400):
        w.step()
        t.append(w.time)
        x.append(np.degrees(w.actuator_states[:, 0]))
    t, x = np.array(t), np.array(x)
    ref = closed_form_deg(t, tau)
    # the input ramps in steps of ρ·dt held over each step: at most ρ·dt = 0.1 deg ahead
    assert np.abs(x[:, 0] - ref).max() < RATE_DEGPS * 0.01
    assert np.abs(x[:, 1] + ref).max() < RATE_DEGPS * 0.01
    assert np.abs(np.diff(x, axis=0)).max() / 0.01 <= RATE_DEGPS * (1 + 1e-9)
    assert np.degrees(w.controls[0, 0]) == pytest.approx(STEP_DEG)  # the command, not the ramp
    # without the limit the same step is far faster (Δ/τ = 60 deg/s at the start)
    w0 = World("remus100_fossen", n=1, dt=0.01, hydro=False)
    w0.set_controls(math.radians(STEP_DEG), 0.0, 0.0)
    w0.step(10)
    assert np.degrees(w0.actuator_states[0, 0]) > 3 * x[9, 0]


def test_reference_integrator_applies_the_same_limit(tmp_path):
    veh = _limited_vehicle(tmp_path)
    tau = veh.hydro["hydro_fin_time_constant"]
    state0 = np.zeros(16)
    state0[3] = 1.0
    state0[7] = 1.5
    t_eval = np.linspace(0.0, 4.0, 81)
    # two knots with the same command: the ramp must continue across the knot
    t, y = integrate_reference(veh, [0.0, 1.0, 4.0], [[math.radians(STEP_DEG), 0, 1000]] * 2, state0, t_eval=t_eval)
    assert np.abs(np.degrees(y[:, 13]) - closed_form_deg(t, tau)).max() < 1e-6
