"""The compiled EKF update (auvsim/navigation/ekf_update.py) against the update written out in numpy
(ekf_update.update_numpy: the equations of the module doc one by one, with explicit inverses), on
random states with and without clones."""

from __future__ import annotations

import numpy as np
import pytest

from auvsim.navigation import ekf_update
from auvsim.navigation.strapdown import exp_so3


@pytest.mark.parametrize("n, m, h_cols", [(15, 1, 15), (15, 4, 15), (21, 3, 21), (21, 3, 15)])
def test_compiled_update_equals_the_numpy_equations(n, m, h_cols):
    rng = np.random.default_rng(n * 10 + m + h_cols)
    A = rng.normal(size=(n, n)) * 0.1
    P = A @ A.T + np.eye(n) * 1e-3
    H = rng.normal(size=(m, h_cols))
    R = np.diag(rng.uniform(0.01, 0.1, m))
    r = rng.normal(size=m) * 0.05
    state = (
        rng.normal(size=3),
        rng.normal(size=3),
        exp_so3(rng.normal(size=3)),
        rng.normal(size=3) * 1e-3,
        rng.normal(size=3) * 1e-5,
        rng.normal(size=3),
        exp_so3(rng.normal(size=3)),
    )
    P_ref, state_ref = P.copy(), tuple(x.copy() for x in state)
    nis_ref, applied_ref = ekf_update.update_numpy(P_ref, H, R, r, -1.0, *state_ref)
    P_c, state_c = P.copy(), tuple(x.copy() for x in state)
    nis, applied = ekf_update.update(P_c, H, R, r, -1.0, *state_c)
    assert applied and applied_ref
    assert nis == pytest.approx(nis_ref, rel=1e-10)
    np.testing.assert_allclose(P_c, P_ref, rtol=1e-9, atol=1e-14)
    for got, want in zip(state_c, state_ref):
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-14)
    for C in (state_c[2], state_c[6]):  # still rotations
        np.testing.assert_allclose(C @ C.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(C) == pytest.approx(1.0, abs=1e-12)
    if n == 15:  # the clones' arrays are not touched with 15 states
        assert np.array_equal(state_c[5], state[5]) and np.array_equal(state_c[6], state[6])
    # a gate below this innovation's NIS: nothing applied, the NIS still returned
    P_g, state_g = P.copy(), tuple(x.copy() for x in state)
    nis_g, applied_g = ekf_update.update(P_g, H, R, r, 0.5 * nis_ref, *state_g)
    assert not applied_g and nis_g == pytest.approx(nis_ref, rel=1e-10)
    assert np.array_equal(P_g, P) and all(np.array_equal(a, b) for a, b in zip(state_g, state))
