"""Random streams: one registry, every purpose its own stream, batch-independent."""

import numpy as np
import pytest

from auvsim import rng


def test_stream_ids_are_unique():
    assert len(set(rng.STREAMS.values())) == len(rng.STREAMS)
    assert len(set(rng.PLAN_STREAMS.values())) == len(rng.PLAN_STREAMS)
    assert rng.SPLIT_STREAM not in rng.PLAN_STREAMS.values()


def test_every_purpose_draws_a_different_stream():
    seeds = rng.vehicle_seeds(123, 3)
    draws = {p: np.stack([g.standard_normal(8) for g in rng.generators(seeds, p)]) for p in rng.STREAMS}
    names = sorted(draws)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert not np.allclose(draws[a], draws[b]), (a, b)
    # and vehicles differ within one purpose
    d = draws["dvl"]
    assert not np.allclose(d[0], d[1])


def test_waves_and_dvl_noise_are_independent():
    """The bug of format version 1: waves and DVL shared a stream."""
    seeds = rng.vehicle_seeds(0, 1)
    w = rng.generators(seeds, "waves")[0].uniform(size=1000)
    d = rng.generators(seeds, "dvl")[0].uniform(size=1000)
    assert abs(np.corrcoef(w, d)[0, 1]) < 0.1


def test_unknown_purpose_is_named():
    with pytest.raises(KeyError, match="tide"):
        rng.generators(rng.vehicle_seeds(0, 1), "tide")
