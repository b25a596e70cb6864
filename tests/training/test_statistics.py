"""Band-power fractions of auvsim.data.statistics against sinusoids of known period."""

import numpy as np
import pytest

from auvsim.data.statistics import band_power_fractions


def test_sinusoids_land_in_their_period_band():
    t = np.arange(400.0)  # 1 Hz, like the DVL
    rng = np.random.default_rng(0)
    x = np.stack([np.sin(2 * np.pi * t / 5.5), np.sin(2 * np.pi * t / 40.0), 0.1 * rng.normal(size=t.size)], axis=1)
    frac = band_power_fractions([x, x[::-1].copy()], 1.0)
    assert frac.shape == (5, 3)
    assert frac[3, 0] > 0.9  # 5.5 s -> 4-8 s band
    assert frac[1, 1] > 0.9  # 40 s -> 20-60 s band
    # white noise: power spread evenly over frequency, so the 2-4 s band (0.25-0.5 Hz) holds about half
    assert 0.35 < frac[4, 2] < 0.65
    np.testing.assert_allclose(frac.sum(0), 1.0, atol=1e-12)


def test_nan_samples_are_interpolated_and_all_nan_rejected():
    t = np.arange(256.0)
    x = np.sin(2 * np.pi * t / 6.0)[:, None]
    y = x.copy()
    y[100:103] = np.nan
    np.testing.assert_allclose(band_power_fractions([y], 1.0), band_power_fractions([x], 1.0), atol=0.02)
    with pytest.raises(ValueError, match="NaN throughout"):
        band_power_fractions([np.full((50, 1), np.nan)], 1.0)


def test_short_series_are_skipped():
    x = np.sin(2 * np.pi * np.arange(300.0) / 5.0)[:, None]
    np.testing.assert_allclose(band_power_fractions([x, x[:50]], 1.0), band_power_fractions([x], 1.0))
    with pytest.raises(ValueError, match="at least 128 samples"):
        band_power_fractions([x[:50]], 1.0)
