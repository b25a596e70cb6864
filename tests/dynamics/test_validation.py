"""The validation maneuvers against independent computations (closed forms and scipy equilibria)."""

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from auvsim.dynamics.steady import SteadyState, solve_steady
from auvsim.dynamics.validate import fit_circle, main, validation_runs
from auvsim.vehicles.loader import load_vehicle


@pytest.fixture(scope="module")
def remus():
    figures, truth = validation_runs("remus100_fossen")
    return figures, truth


def test_steady_surge_is_thrust_drag_equilibrium(remus):
    """Level straight run: (1 − t)·X_prop(u) = ½ρu²·S·CD0 + D11·e^(−3u)·u, written out here."""
    v = load_vehicle("remus100_fossen")
    rho, D, n = 1026.0, 0.14, 1525 / 60
    S, CD0 = 0.7 * 1.6 * 0.19, 0.42 * math.pi * 0.095**2 / (0.7 * 1.6 * 0.19)
    M11 = v.M[0, 0]

    def net(u):
        Ja_term = 0.944 * u / D * n
        X = rho * D**4 * (0.4566 * n * n + (0.1798 - 0.4566) / 0.6632 * Ja_term)
        return 0.9 * X - 0.5 * rho * u * u * S * CD0 - M11 / 20 * math.exp(-3 * u) * u

    u_eq = brentq(net, 0.1, 5.0, xtol=1e-12)
    figures, _ = remus
    assert figures["steady_surge_mps"] == pytest.approx(u_eq, rel=1e-4)
    # published REMUS 100 cruise ~ 2.5 m/s at full rpm (Fossen's J_max assumes 2.5 m/s at 1525 rpm)
    assert 2.3 < u_eq < 2.7


def test_steady_roll_balances_propeller_torque(remus):
    """0.1·Q_prop = W·z_g·sin φ at the steady speed."""
    figures, _ = remus
    rho, D, n, u = 1026.0, 0.14, 1525 / 60, figures["steady_surge_mps"]
    Q = rho * D**5 * (0.0700 * n * n + (0.0312 - 0.0700) / 0.6632 * 0.944 * u / D * n)
    W = 31.029384975800248 * 9.81
    phi = math.degrees(math.asin(0.1 * Q / (W * 0.02)))
    assert figures["steady_roll_deg"] == pytest.approx(phi, rel=1e-3)


def test_turn_matches_steady_turn_equilibrium(remus):
    figures, truth = remus
    v = load_vehicle("remus100_fossen")
    s = solve_steady(v, math.radians(10), 0.0, 1525.0, SteadyState(2.5, 0, 0, 0, 0, 0.1))
    assert figures["steady_yaw_rate_degps"] == pytest.approx(math.degrees(s.yaw_rate), rel=1e-4)
    assert figures["turning_diameter_m"] == pytest.approx(s.turning_diameter, rel=1e-3)
    # the circle fit agrees with diameter = 2U/r from the simulated speed and yaw rate
    t = truth.time_s
    last = t > 150
    U = np.hypot(*np.gradient(truth.pos_ned_m[last, 1, :2], t[last], axis=0).T).mean()
    assert figures["turning_diameter_m"] == pytest.approx(
        2 * U / math.radians(figures["steady_yaw_rate_degps"]), rel=1e-3
    )


def test_stern_planes_pitch_matches_steady_glide(remus):
    figures, _ = remus
    s = solve_steady(load_vehicle("remus100_fossen"), 0.0, math.radians(5), 1525.0)
    assert figures["steady_pitch_deg"] == pytest.approx(math.degrees(s.pitch), rel=1e-3)
    assert figures["steady_pitch_deg"] < 0  # positive stern planes pitch the nose down


def test_snapir_top_speed_near_sea_data():
    from auvsim.dynamics.steady import surge_speed

    v = load_vehicle("snapir_a18d")
    assert surge_speed(v, v.max_rpm) == pytest.approx(2.8, abs=0.02)


def test_fit_circle_recovers_a_circle():
    th = np.linspace(0, 5, 200)
    cx, cy, r = fit_circle(3 + 7 * np.cos(th), -2 + 7 * np.sin(th))
    assert (cx, cy, r) == pytest.approx((3, -2, 7), abs=1e-9)


def test_validate_cli_prints_json(capsys):
    assert main(["remus100_fossen"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {
        "steady_surge_mps",
        "steady_roll_deg",
        "steady_yaw_rate_degps",
        "turning_diameter_m",
        "steady_pitch_deg",
    }


def test_unknown_vehicle_is_a_clear_error(capsys):
    from auvsim.dynamics.validate import main

    assert main(["no_such_vehicle"]) == 2
    assert "unknown vehicle 'no_such_vehicle'" in capsys.readouterr().err
