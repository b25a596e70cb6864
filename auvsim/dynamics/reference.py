"""Independent integration of the same equations of motion with scipy's solve_ivp.

Used to check the MuJoCo world: the state is integrated directly as
[pos_ned (m), q_nb, v_b FRD (m/s), w_b FRD (rad/s), actuator states], with
quaternion kinematics q̇ = ½ q ⊗ [0, ω] and first-order saturated actuators,
using the numpy HydroModel (not the compiled kernel) for ν̇.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from auvsim.dynamics.hydrodynamics import HydroModel
from auvsim.environment.waves import WaveField, wave_wrench
from auvsim.frames import quat_to_rotmat
from auvsim.vehicles.loader import Vehicle


def quat_derivative(q: np.ndarray, w_b: np.ndarray) -> np.ndarray:
    """q̇ for q_nb (w, x, y, z) and body rate w_b FRD [rad/s]."""
    w, x, y, z = q
    p, qq, r = w_b
    return 0.5 * np.array(
        [
            -x * p - y * qq - z * r,
            w * p + y * r - z * qq,
            w * qq + z * p - x * r,
            w * r + x * qq - y * p,
        ]
    )


def integrate_reference(
    vehicle: Vehicle,
    t_knots,
    commands,
    state0,
    current_ned=(0.0, 0.0, 0.0),
    t_eval=None,
    rtol=1e-10,
    atol=1e-10,
    waves: WaveField | None = None,
):
    """Integrate one vehicle through piecewise-constant commands.

    t_knots: [K+1] times [s] where commands change; commands: [K, 3] rudder [rad],
    stern planes [rad], propeller [rpm] held on [t_k, t_k+1); state0: 16-vector as
    above; current_ned: constant current NED [m/s]; waves: a one-vehicle WaveField,
    evaluated continuously at the vehicle's position (velocity added to the
    current, fluid acceleration as Froude–Krylov and added-mass wrench).
    Returns (t [M], states [M, 16]) at t_eval (default: the knots).
    """
    hm = HydroModel(vehicle)
    h = vehicle.hydro
    fin = vehicle.fin_max_rad
    lim = np.array([fin, fin, vehicle.max_rpm])
    tau = np.array([h["hydro_fin_time_constant"]] * 2 + [h["hydro_prop_time_constant"]])
    vc = np.asarray(current_ned, float)[None, :]
    t_knots = np.asarray(t_knots, float)
    t_eval = t_knots if t_eval is None else np.asarray(t_eval, float)

    m_displaced = hm.B / h["hydro_gravity"]
    rate = np.deg2rad(h.get("hydro_fin_rate_max_degps", 0.0))  # fin slew-rate limit [rad/s], 0: none
    ramp = {"start": np.asarray(state0, float)[13:15].copy(), "t0": float(t_knots[0])}

    def fin_input(t, cmd):
        """The command entering the fin lag: with a rate limit, a ramp from the input at the
        knot towards the (saturated) command at the limit rate; the propeller is not limited."""
        c = np.clip(cmd, -lim, lim)
        if rate > 0:
            c = c.copy()
            step = rate * (t - ramp["t0"])
            c[:2] = ramp["start"] + np.clip(c[:2] - ramp["start"], -step, step)
        return c

    def rhs(t, y, cmd):
        q = y[3:7] / np.linalg.norm(y[3:7])
        C = quat_to_rotmat(q)
        v_b, w_b, act = y[7:10], y[10:13], y[13:16]
        water, tau_ext = vc[0], None
        if waves is not None:
            v_w, a_w = waves.kinematics(y[None, :3], t)
            water = vc[0] + v_w[0]
            tau_ext = wave_wrench(C[None], a_w, hm.M_a, m_displaced, hm.r_b)
        v_c_b = C.T @ water
        nu_dot, _ = hm.accelerations(C[None], v_b[None], w_b[None], v_c_b[None], act[None], tau_ext)
        dy = np.empty(16)
        dy[:3] = C @ v_b
        dy[3:7] = quat_derivative(q, w_b)
        dy[7:13] = nu_dot[0]
        dy[13:16] = (fin_input(t, cmd) - act) / tau
        return dy

    y = np.asarray(state0, float).copy()
    out = np.empty((len(t_eval), 16))
    for k in range(len(t_knots) - 1):
        t0, t1 = t_knots[k], t_knots[k + 1]
        sol = solve_ivp(
            rhs,
            (t0, t1),
            y,
            method="DOP853",
            rtol=rtol,
            atol=atol,
            dense_output=True,
            args=(np.asarray(commands[k], float),),
        )
        if not sol.success:
            raise RuntimeError(f"reference integration failed on [{t0}, {t1}]: {sol.message}")
        last = k == len(t_knots) - 2
        sel = (t_eval >= t0) & ((t_eval <= t1) if last else (t_eval < t1))
        if sel.any():
            out[sel] = sol.sol(t_eval[sel]).T
        y = sol.y[:, -1]
        ramp["start"], ramp["t0"] = fin_input(t1, np.asarray(commands[k], float))[:2], t1
    return t_eval, out
