"""experiments/current_sea.py: the body rates it derives from Snapir's 1 Hz Euler angles, against the
closed-form vehicle of tests/estimation/test_current_model.py."""

from __future__ import annotations

import numpy as np

from auvsim import frames
from experiments.current_sea import body_rates
from tests.estimation.test_current_model import PITCH, ROLL, _swing, _vehicle


def test_the_sea_checks_body_rates_from_euler_angles_match_the_closed_form():
    """experiments/current_sea.body_rates against _vehicle's ω_b (a rotation about NED down at constant
    roll and pitch) from its 1 Hz Euler angles, splined to 100 Hz; and a lag takes later angles."""
    t = np.arange(0.0, 120.0 + 1e-9, 1.0)
    psi = _swing(t)[0]
    euler = np.stack([np.full_like(t, ROLL), np.full_like(t, PITCH), np.angle(np.exp(1j * psi))], -1)  # wrapped
    t_imu, w, q = body_rates(t, euler)
    inner = (t_imu > 5) & (t_imu < 115)  # away from the spline's free ends
    _, w_true, _ = _vehicle(t_imu)
    # a cubic spline through 1 Hz samples of a 40 s sinusoid: its derivative to ~1e-4 of the rate
    np.testing.assert_allclose(w[inner], w_true[inner], atol=2e-5)
    np.testing.assert_allclose(frames.quat_to_rotmat(q[inner]), _vehicle(t_imu[inner])[0], atol=1e-6)
    t_lag, w_lag, _ = body_rates(t, euler, lag_s=2.0)
    k = np.searchsorted(t_lag, 45.0)
    np.testing.assert_allclose(w_lag[k], _vehicle(np.array([47.0]))[1][0], atol=2e-5)
