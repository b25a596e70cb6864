"""Gauss–Markov current statistics and reproducibility."""

import numpy as np
import pytest

from auvsim.environment.current import CurrentConfig, OceanCurrent


def test_gauss_markov_statistics():
    """Stationary std σ and lag-1 correlation exp(−dt/τ), over 2e5 steps of 100 vehicles."""
    cfg = CurrentConfig(speed_mps=0.3, direction_deg=90, sigma_mps=0.1, tau_s=20.0)
    c = OceanCurrent([cfg] * 100, seeds=5)
    dt, K = 1.0, 2000
    xs = np.empty((K, 100))
    for k in range(K):
        c.step(dt)
        xs[k] = c.v_ned[:, 1]
    dev = xs - 0.3
    # 2e5 samples with correlation time 20 steps: ~1e4 effective samples -> std error ~1 %
    assert dev.std() == pytest.approx(0.1, rel=0.04)
    assert dev.mean() == pytest.approx(0.0, abs=0.006)
    rho = (dev[1:] * dev[:-1]).mean() / dev.var()
    assert rho == pytest.approx(np.exp(-dt / 20.0), abs=0.01)
    assert np.all(c.v_ned[:, 2] == 0)


def test_constant_current_and_seed():
    c = OceanCurrent([CurrentConfig(speed_mps=0.5, direction_deg=45)], seeds=1)
    c.step(1.0)
    np.testing.assert_allclose(c.v_ned[0], [0.5 / np.sqrt(2), 0.5 / np.sqrt(2), 0], atol=1e-15)
    a = OceanCurrent([CurrentConfig(sigma_mps=0.1)] * 3, seeds=9)
    b = OceanCurrent([CurrentConfig(sigma_mps=0.1)] * 3, seeds=9)
    # a vehicle's stream does not depend on the batch: vehicle 1 of a batch of 3 = alone with its seed
    from auvsim.rng import vehicle_seeds

    alone = OceanCurrent([CurrentConfig(sigma_mps=0.1)], seeds=[vehicle_seeds(9, 3)[1]])
    for _ in range(3000):
        a.step(0.1)
        b.step(0.1)
        alone.step(0.1)
    np.testing.assert_array_equal(a.v_ned, b.v_ned)
    np.testing.assert_array_equal(a.v_ned[1], alone.v_ned[0])
