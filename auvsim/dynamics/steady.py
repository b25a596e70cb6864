"""Steady states of the equations of motion, solved with scipy (no time integration).

A steady helical motion has constant body velocity, roll φ, pitch θ and yaw
rate ψ̇, so ω_b = ψ̇ [−sin θ, cos θ sin φ, cos θ cos φ] and ν̇ = 0. Solving
ν̇(u, v, w, φ, θ, ψ̇) = 0 for fixed actuator settings gives the steady straight
run, the steady turn and the steady planes-down glide independently of any
integrator, to check the simulated figures against.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.optimize import brentq, root

from auvsim.dynamics.hydrodynamics import HydroModel
from auvsim.frames import euler_to_rotmat
from auvsim.vehicles.loader import Vehicle, VehicleConfigError


@dataclasses.dataclass(frozen=True)
class SteadyState:
    """Steady helical motion: body velocity FRD [m/s], roll/pitch [rad], yaw rate [rad/s]."""

    u: float
    v: float
    w: float
    roll: float
    pitch: float
    yaw_rate: float

    @property
    def w_b(self) -> np.ndarray:
        """Body angular rate FRD [rad/s]."""
        r, p, y = self.roll, self.pitch, self.yaw_rate
        return y * np.array([-np.sin(p), np.cos(p) * np.sin(r), np.cos(p) * np.cos(r)])

    @property
    def horizontal_speed(self) -> float:
        """Horizontal ground speed [m/s] (NED north/east components of the velocity)."""
        C = euler_to_rotmat(self.roll, self.pitch, 0.0)
        v_n = C @ np.array([self.u, self.v, self.w])
        return float(np.hypot(v_n[0], v_n[1]))

    @property
    def turning_diameter(self) -> float:
        """Diameter of the horizontal circle [m] = 2 U_h / |ψ̇| (inf for a straight run)."""
        return 2 * self.horizontal_speed / abs(self.yaw_rate) if self.yaw_rate else np.inf


def _nu_dot(hm: HydroModel, x: np.ndarray, act: np.ndarray) -> np.ndarray:
    u, v, w, roll, pitch, yaw_rate = x
    s = SteadyState(u, v, w, roll, pitch, yaw_rate)
    C = euler_to_rotmat(roll, pitch, 0.0)
    nu_dot, _ = hm.accelerations(C[None], np.array([[u, v, w]]), s.w_b[None], np.zeros((1, 3)), act[None])
    return nu_dot[0]


def surge_speed(vehicle: Vehicle, rpm: float) -> float:
    """Level straight-run speed [m/s] where thrust balances drag (brentq on u̇ = 0)."""
    hm = HydroModel(vehicle)
    act = np.array([0.0, 0.0, rpm])

    def f(u):
        return _nu_dot(hm, np.array([u, 0, 0, 0, 0, 0.0]), act)[0]

    lo, hi = f(1e-6), f(20.0)
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo * hi > 0:
        raise VehicleConfigError(
            f"{vehicle.name}: no level speed in (0, 20] m/s balances thrust and drag at {rpm:g} rpm "
            f"(surge acceleration {lo:.3g} m/s² at rest, {hi:.3g} at 20 m/s): check hydro_prop_max_rpm, "
            "hydro_prop_kt and the hull drag fields"
        )
    return brentq(f, 1e-6, 20.0, xtol=1e-14)


def solve_steady(
    vehicle: Vehicle, rudder_rad: float, stern_rad: float, rpm: float, guess: SteadyState | None = None
) -> SteadyState:
    """Steady helical motion for constant actuator states (no current); raises if none is found."""
    hm = HydroModel(vehicle)
    act = np.array([rudder_rad, stern_rad, rpm])
    if guess is None:
        guess = SteadyState(surge_speed(vehicle, rpm), 0, 0, 0, 0, 0)
    x0 = np.array(dataclasses.astuple(guess), float)
    sol = root(lambda x: _nu_dot(hm, x, act), x0, method="hybr", tol=1e-14)
    res = np.abs(_nu_dot(hm, sol.x, act)).max()
    if not sol.success and res > 1e-10:
        raise RuntimeError(f"no steady state found for act={act}: {sol.message} (residual {res:.2e})")
    return SteadyState(*map(float, sol.x))
