"""Seabed heightfields: kinds, reproducibility, and altitude queries that agree with MuJoCo rays."""

import math

import mujoco
import numpy as np
import pytest

from auvsim import frames
from auvsim.dynamics.world import World
from auvsim.environment.seabed import Seabed, SeabedConfig


@pytest.mark.parametrize("kind", ["flat", "sloped", "rough", "canyon"])
def test_altitude_matches_mujoco_vertical_rays(kind):
    w = World("remus100_fossen", n=1, seabed=SeabedConfig(kind=kind, depth_m=50, size_m=1000, seed=7))
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-480, 480, 300), rng.uniform(-480, 480, 300), rng.uniform(0, 20, 300)])
    down = frames.ned_to_mj(np.array([0, 0, 1.0]))
    alt = w.seabed.altitude(pts)
    pts, alt = pts[alt > 0], alt[alt > 0]  # points above the seabed
    assert len(pts) > 100
    ray = np.array([mujoco.mj_rayHfield(w.model, w.data, w.seabed_geom, frames.ned_to_mj(p), down) for p in pts])
    # MuJoCo stores the heightfield in float32: agreement to ~1e-6 of the relief range
    tol = 1e-5 * max(1.0, np.ptp(w.seabed.relief_m))
    np.testing.assert_allclose(ray, alt, atol=tol)


def test_kinds_have_their_shape():
    flat = Seabed(SeabedConfig(kind="flat", depth_m=40, size_m=500))
    assert np.all(flat.relief_m == 0) and flat.seabed_depth(10, -20) == pytest.approx(40)
    slope = Seabed(SeabedConfig(kind="sloped", slope_deg=5, slope_direction_deg=90, size_m=500))
    # rising towards the east: 100 m east is tan 5° · 100 m shallower
    assert slope.seabed_depth(0, 0) - slope.seabed_depth(0, 100) == pytest.approx(
        100 * math.tan(math.radians(5)), rel=1e-9
    )
    rough = Seabed(SeabedConfig(kind="rough", roughness_m=2.0, size_m=1000))
    assert rough.relief_m.std() == pytest.approx(2.0, rel=1e-9)
    canyon = Seabed(SeabedConfig(kind="canyon", canyon_depth_m=30, size_m=1000, seed=1))
    assert canyon.relief_m.min() < -25 and canyon.max_slope_deg() > 45


def test_seeded_and_bounded():
    a = Seabed(SeabedConfig(kind="rough", seed=3, size_m=500)).relief_m
    b = Seabed(SeabedConfig(kind="rough", seed=3, size_m=500)).relief_m
    c = Seabed(SeabedConfig(kind="rough", seed=4, size_m=500)).relief_m
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.isnan(Seabed(SeabedConfig(size_m=500)).seabed_depth(400, 0))  # off the grid


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"kind": "mountain"}, "seabed.kind"),
        ({"depth_m": -5}, "seabed.depth_m"),
        ({"roughness_m": -1}, "seabed.roughness_m"),
    ],
)
def test_bad_seabed_config(kwargs, field):
    with pytest.raises(ValueError, match=field):
        SeabedConfig(**kwargs)


def test_shared_seabed_is_made_once_per_configuration_and_read_only():
    """Seabed.shared: what generate's batches use, one object per configuration, equal to a fresh one,
    and no caller may change it (its arrays refuse writes)."""
    c = SeabedConfig(kind="rough", size_m=400.0, resolution_m=10.0, seed=3)
    a, b = Seabed.shared(c), Seabed.shared(SeabedConfig(kind="rough", size_m=400.0, resolution_m=10.0, seed=3))
    assert a is b and Seabed.shared(SeabedConfig(kind="rough", size_m=400.0, resolution_m=10.0, seed=4)) is not a
    fresh = Seabed(c)
    np.testing.assert_array_equal(a.relief_m, fresh.relief_m)
    with pytest.raises(ValueError, match="read-only"):
        a.relief_m[0, 0] = 1.0
