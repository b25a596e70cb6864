"""Compiled stepping (World.advance, auvsim.dynamics.stepper) against stepping in Python.

simulate.run(compiled=True) steps the runs between the controller's and the Python
sensors' steps in one compiled call and records truth, the IMU and the depth sensor
inside it; every recorded array must equal, bit for bit, what the Python loop
(compiled=False, one World.step per step) records."""

import mujoco
import numpy as np
import pytest

from auvsim.dynamics.simulate import run
from auvsim.dynamics.world import DISABLED_MUJOCO, SimulationDiverged, World, disabled_mujoco_bits
from auvsim.environment.current import CurrentConfig
from auvsim.environment.seabed import Seabed, SeabedConfig
from auvsim.environment.waves import WaveConfig
from auvsim.guidance.fleet import MissionController
from auvsim.guidance.maneuvers import random_mission
from auvsim.sensors.dvl import DVL, DVLConfig
from auvsim.sensors.imu import IMU, DepthSensor, DepthSensorConfig, IMUConfig

SEEDS = [11, 12, 13]


def _setup(compiled_callback=True, waves=True, increments=False, all_of_mujoco=False):
    n = len(SEEDS)
    world = World(
        "snapir_a18d",
        n=n,
        callback="compiled" if compiled_callback else "python",
        currents=CurrentConfig(speed_mps=0.3, direction_deg=40, sigma_mps=0.05, tau_s=50),
        current_seed=SEEDS,
        waves=WaveConfig(significant_height_m=1.0, peak_period_s=5.0) if waves else None,
        wave_seed=SEEDS,
        seabed=Seabed(SeabedConfig(kind="rough", depth_m=40.0, size_m=1000.0)),
    )
    if all_of_mujoco:  # the features World disables switched back on
        world.model.opt.disableflags &= ~disabled_mujoco_bits()
    missions = [random_mission(s, 30.0) for s in SEEDS]
    MissionController.initial_state(world, missions, origin_ne_m=np.array([[0, 0], [50, 0], [0, 50]]))
    controller = MissionController(world, missions, 0.1)
    sensors = [
        DVL(
            DVLConfig(), SEEDS, per_vehicle=[{"latency_s": 0.23}, {"latency_s": -0.1}, {}], latency_range_s=(-0.1, 0.3)
        ),
        IMU(IMUConfig(increments=increments), SEEDS),
        DepthSensor(DepthSensorConfig(lever_arm_m=(0.3, 0.0, -0.1)), SEEDS),
    ]
    return world, controller, sensors


def _record(compiled, **kw):
    world, controller, sensors = _setup(**kw)
    truth = run(world, 30.0, controller, control_every=10, record_every=2, sensors=sensors, compiled=compiled)
    out = {f"truth/{k}": v for k, v in truth.arrays.items()}
    out["truth/time_s"] = truth.time_s
    for name, s in zip(("dvl", "imu", "depth"), sensors):
        out.update({f"{name}/{k}": np.asarray(v) for k, v in s.result().items()})
    out["state"] = np.concatenate([world.data.qpos, world.data.qvel, world.data.act, [world.data.time]])
    return out


@pytest.mark.parametrize("waves, increments", [(True, False), (False, False), (True, True)])
def test_compiled_stepping_records_bit_identical_arrays(waves, increments):
    py, fast = _record(False, waves=waves, increments=increments), _record(True, waves=waves, increments=increments)
    assert py.keys() == fast.keys()
    for key in py:
        np.testing.assert_array_equal(fast[key], py[key], err_msg=key)
    assert py["truth/time_s"][-1] == pytest.approx(30.0)
    assert np.ptp(py["truth/pos_ned_m"][:, :, 0]) > 10  # the vehicles moved
    assert np.isfinite(py["depth/depth_m"]).all() and np.ptp(py["imu/specific_force_mps2"]) > 0.1
    lag = py["dvl/time_s"][:, None] - py["dvl/measured_at_s"]  # each vehicle's own latency
    np.testing.assert_allclose(lag, np.broadcast_to([0.23, -0.1, 0.0], lag.shape), atol=1e-9)
    assert np.isfinite(py["dvl/velocity_dvl_mps"]).mean() > 0.5


def test_the_mujoco_features_the_world_disables_change_nothing():
    """World's model skips contacts, the constraint solver, friction loss and joint damping
    (DISABLED_MUJOCO, for speed); with them switched back on every recorded array is the same."""
    assert all(getattr(mujoco.mjtDisableBit, f"mjDSBL_{n.upper()}") for n in DISABLED_MUJOCO)
    world, _, _ = _setup()
    assert world.model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    lean, full = _record(True), _record(True, all_of_mujoco=True)
    for key in lean:
        np.testing.assert_array_equal(full[key], lean[key], err_msg=key)


def test_run_uses_the_compiled_loop_only_where_the_world_can():
    world, controller, sensors = _setup(compiled_callback=False)
    assert not world.can_advance
    with pytest.raises(RuntimeError, match="compiled"):
        run(world, 1.0, controller, sensors=sensors, compiled=True)
    run(world, 1.0, controller, sensors=sensors)  # the default falls back to the Python loop
    assert _setup()[0].can_advance


def test_advance_outside_stepping_is_refused():
    world = _setup()[0]
    with pytest.raises(RuntimeError, match="stepping"):
        world.advance(1, [-1], (), [], ())


def _divergence(compiled) -> str:
    world, controller, sensors = _setup()
    world.external_wrench_b = np.array([[0, 0, 0, 0, 0, 0], [0, 0, 0, 1e9, 0, 0], [0, 0, 0, 0, 0, 0]])
    with pytest.raises(SimulationDiverged) as info:
        run(world, 5.0, None, sensors=sensors, compiled=compiled)
    assert info.value.vehicle == 1 and "diverged at t = " in str(info.value)
    return str(info.value)


def test_divergence_is_reported_the_same_way():
    """A vehicle spun up by a huge roll moment diverges at the same step with the same message."""
    assert _divergence(True) == _divergence(False)


def test_compiled_kinematics_is_bit_identical_to_numpy():
    """World.kinematics (frames_jit.mj_kinematics) against the numpy reference on a moving, turning
    batch whose quaternions MuJoCo has integrated (not exactly unit)."""
    world = _setup()[0]
    world.step(137)
    for a, b in zip(world.kinematics(), world.kinematics_numpy()):
        np.testing.assert_array_equal(a, b)
    assert np.abs(world.kinematics()[4]).max() > 1e-3  # the vehicles turn


def test_advance_refuses_rows_outside_its_buffers():
    """The compiled loop does not check bounds; World.advance refuses what would write past a buffer."""
    from auvsim.dynamics.truth import TruthRecorder
    from auvsim.sensors.common import NO_TAP as _NO_TAP

    world = _setup()[0]
    rec = TruthRecorder(5, world.n, 9.81)
    with world.stepping():
        with pytest.raises(ValueError, match="row 5"):
            world.advance(2, [4, 5], rec.rows(), [[-1, -1]], (_NO_TAP,))
        with pytest.raises(ValueError, match="do not fit"):
            world.advance(1, [0], TruthRecorder(5, world.n + 1, 9.81).rows(), [[-1]], (_NO_TAP,))
        with pytest.raises(ValueError, match="need 2 truth rows"):
            world.advance(2, [0], rec.rows(), [[-1, -1]], (_NO_TAP,))
        world.advance(2, [3, 4], rec.rows(), [[-1, -1]], (_NO_TAP,))  # the last rows fit
        small = TruthRecorder(4, world.n, 9.81)  # other buffers after these: their own sizes count
        with pytest.raises(ValueError, match="row 4"):
            world.advance(1, [4], small.rows(), [[-1]], (_NO_TAP,))
        n = world.n
        tap = (
            np.zeros(3),
            np.zeros((3, n, 3)),
            np.zeros((3, n, 6)),
            *(np.zeros((3, n, 3)),) * 3,
            np.zeros((3, n, 3, 3)),
        )
        with pytest.raises(ValueError, match="row 3"):
            world.advance(2, [-1, -1], rec.rows(), [[2, 3]], (tap,))
        world.advance(0, [], rec.rows(), [[]], (tap,))  # no steps: nothing to check
        plan = world.advancer([0, 1], rec.rows(), [[-1, -1]], (_NO_TAP,))
        with pytest.raises(ValueError, match="outside the plan"):
            plan(1, 3)  # the compiled loop would read the rows past the plan
    assert rec.time_s[4] == pytest.approx(0.01)


def test_compiled_entry_is_the_overload_of_exactly_those_types():
    """The stepper calls advance's compiled entry point directly (no typing per call): it must be the
    overload of the arguments' exact types, and the dispatcher where none is (a converting match)."""
    import numba

    from auvsim.dynamics.stepper import compiled_entry

    @numba.njit
    def scaled(x, k):
        return x * k

    x = np.arange(4.0)
    scaled(x, 2.0)  # typed and compiled for (float64 array, float64)
    entry = compiled_entry(scaled, (x, 2.0))
    assert entry is not scaled
    np.testing.assert_array_equal(entry(x, 3.0), x * 3.0)
    # an int k has no overload of its own (the dispatcher converts it): the dispatcher is returned
    assert compiled_entry(scaled, (x, 2)) is scaled
    assert compiled_entry(scaled, (x[::2], 2.0)) is scaled  # another layout: no overload either
