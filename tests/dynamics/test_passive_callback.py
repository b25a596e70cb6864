"""The compiled passive-force callback (auvsim.dynamics.passive_callback) against the Python one.

Both call the same kernel; the compiled one must give bit-identical states and captured
evaluations, serve only the World that installed it, and let several Worlds take turns."""

import sys

import numpy as np
import pytest

from auvsim.dynamics import passive_callback
from auvsim.dynamics.world import World
from auvsim.environment.current import CurrentConfig
from auvsim.environment.waves import WaveConfig


def _world(callback, n=3, waves=True):
    w = World(
        "snapir_a18d",
        n=n,
        callback=callback,
        currents=CurrentConfig(speed_mps=0.3, direction_deg=40, sigma_mps=0.05, tau_s=50),
        current_seed=[1, 2, 3][:n],
        waves=WaveConfig(significant_height_m=1.0, peak_period_s=5.0) if waves else None,
        wave_seed=[4, 5, 6][:n],
    )
    w.set_state(pos_ned=[0, 0, 5], v_b=[2.0, 0.1, 0.0])
    w.set_controls(np.deg2rad([10, -5, 20])[:n], np.deg2rad([-3, 2, 0])[:n], [600, 500, 700][:n])
    return w


def _state(w):
    return np.concatenate([w.data.qpos, w.data.qvel, w.data.act])


def _evals(w):
    e = w.last_eval
    return np.concatenate(
        [[e.time_s], e.C_nb.ravel(), e.v_b.ravel(), e.w_b.ravel(), e.v_c_b.ravel(), e.act.ravel(), e.nu_dot.ravel()]
    )


@pytest.mark.parametrize("waves", [True, False])
def test_compiled_callback_is_bit_identical_to_the_python_one(waves):
    a, b = _world("python", waves=waves), _world("compiled", waves=waves)
    for k in range(60):
        a.step(capture=True)
        b.step(capture=True)
        np.testing.assert_array_equal(_evals(a), _evals(b))  # the first RK4 stage of each step
    a.step(50)
    b.step(50)
    np.testing.assert_array_equal(_state(a), _state(b))
    ea, eb = a.evaluate(), b.evaluate()
    assert ea.time_s == eb.time_s == pytest.approx(1.1)
    np.testing.assert_array_equal(ea.nu_dot, eb.nu_dot)
    assert np.abs(ea.nu_dot).max() > 0.01  # the forcing acts (rudder, propeller, waves)


def test_worlds_take_turns_and_a_world_without_forcing_gets_none():
    """Two compiled Worlds stepped alternately move exactly as each does alone; hydro=False gets no
    forcing (the vehicle coasts: constant velocity in a straight line, MuJoCo's gravity is off)."""
    alone = _world("compiled")
    alone.step(100)
    x, y = _world("compiled"), _world("compiled", n=2, waves=False)
    y_alone = _world("compiled", n=2, waves=False)
    for _ in range(100):
        x.step()
        y.step()
        y_alone.step()
    np.testing.assert_array_equal(_state(x), _state(alone))
    np.testing.assert_array_equal(_state(y), _state(y_alone))
    # one World stepped inside another's stepping block: the outer one is still served after
    x2, y2 = _world("compiled"), _world("compiled", n=2, waves=False)
    with x2.stepping():
        for _ in range(100):
            x2.step()
            y2.step()
    np.testing.assert_array_equal(_state(x2), _state(alone))
    np.testing.assert_array_equal(_state(y2), _state(y_alone))
    free = World("snapir_a18d", n=1, hydro=False)
    free.set_state(v_b=[1.5, 0, 0])
    free.step(100)
    pos, _, _, v_b, w_b = free.kinematics()
    np.testing.assert_allclose(pos[0], [1.5, 0, 0], atol=1e-9)
    np.testing.assert_allclose(v_b[0], [1.5, 0, 0], atol=1e-12)
    assert free.evaluate() is None


def test_external_wrench_assignment_reaches_the_compiled_callback():
    """Assigning external_wrench_b copies into the buffer the callback reads: a sway force on a
    vehicle at rest gives the same sway acceleration with either callback."""
    out = []
    for cb in ("python", "compiled"):
        w = World("remus100_fossen", n=1, callback=cb)
        w.external_wrench_b = [[0.0, 10.0, 0.0, 0.0, 0.0, 0.0]]
        out.append(w.evaluate().nu_dot[0])
    np.testing.assert_array_equal(out[0], out[1])
    assert out[1][1] > 0


def test_unknown_callback_is_refused():
    with pytest.raises(ValueError, match="callback must be 'compiled' or 'python'"):
        World("remus100_fossen", callback="fortran")


def test_a_second_thread_is_refused_while_the_first_steps():
    """The table serves one World of one thread: another thread stepping a compiled World meanwhile
    gets a named error instead of silently unforced dynamics; the Python callback is allowed."""
    import threading

    a = _world("compiled")
    errors = []

    def other(callback):
        try:
            _world(callback).step(5)
        except RuntimeError as exc:
            errors.append(str(exc))

    with a.stepping():
        a.step(5)
        for cb in ("compiled", "python"):
            t = threading.Thread(target=other, args=(cb,))
            t.start()
            t.join()
        a.step(5)
    assert len(errors) == 1 and "another thread" in errors[0]
    ref = _world("compiled")
    ref.step(10)
    np.testing.assert_array_equal(_state(a), _state(ref))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the fixed-address table is Linux's")
def test_the_table_is_at_its_fixed_address_and_a_second_mapping_replaces_nothing():
    """The compiled callback is cached on disk only because its table lies at the same address in every
    process; mapping that address again must fail (MAP_FIXED_NOREPLACE), leaving the table as it is."""
    assert passive_callback.CACHED and passive_callback.TABLE.ctypes.data == passive_callback.FIXED_TABLE_ADDRESS
    saved = passive_callback.TABLE.copy()
    passive_callback.TABLE[passive_callback.SIZE - 1] = 123456789
    try:
        assert passive_callback._map_fixed_table() is None
        assert passive_callback.TABLE[passive_callback.SIZE - 1] == 123456789
    finally:
        passive_callback.TABLE[:] = saved


def test_the_cache_key_follows_the_inlined_kernels_source(monkeypatch):
    """numba keys a cached cfunc on its own file and its closure; the callback's closure holds
    jitcache's digest of the files forcing inlines (the one record of them, as for the njit kernels),
    so an edit of the forcing kernel or of frames_jit is never served from a stale cache."""
    from pathlib import Path

    from auvsim import jitcache
    from auvsim.dynamics.kernel import forcing

    assert {p.name for p in jitcache._FILES[forcing]} >= {"kernel.py", "frames_jit.py"}
    before = jitcache.source_stamp(forcing)
    real = Path.read_bytes
    for name in ("kernel.py", "frames_jit.py"):
        monkeypatch.setattr(
            Path, "read_bytes", lambda self, n=name: real(self) + (b"# edit" if self.name == n else b"")
        )
        assert jitcache.source_stamp(forcing) != before >= 0
    monkeypatch.setattr(Path, "read_bytes", real)
    assert jitcache.source_stamp(forcing) == before


def test_without_source_to_digest_the_callback_is_compiled_uncached(monkeypatch):
    """An install without .py files gives inspect nothing to digest: the callback is then compiled in the
    process (as on other systems), never served from a cache keyed without the kernel's source."""

    def no_source(function):
        raise OSError("could not get source code")

    monkeypatch.setattr(passive_callback.jitcache, "source_stamp", no_source)
    cf = passive_callback._compile()
    assert cf.address != 0 and type(cf._cache).__name__ == "NullCache"  # numba's no-cache
    usual = "FunctionCache" if passive_callback.CACHED else "NullCache"  # on disk where the table is at its address
    assert type(passive_callback.compiled_callback()._cache).__name__ == usual
