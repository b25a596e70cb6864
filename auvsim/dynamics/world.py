"""A MuJoCo world holding N non-interacting vehicles of one type, stepped together.

MuJoCo integrates the rigid bodies (RK4 by default); the hydrodynamic wrench of
all N vehicles is computed at once by the compiled kernel (auvsim.dynamics.kernel,
numba) in MuJoCo's passive-force callback, so it is re-evaluated at every integrator stage. The wrench is
τ_rb = M_RB ν̇ + C_RB(ν) ν with ν̇ the exact solution of the Fossen equations
(see hydrodynamics.py), so MuJoCo's rigid body moves with exactly that ν̇ —
added mass included, no lag. MuJoCo's gravity is off: weight and buoyancy are
part of g(η). The actuator states (rudder, stern planes, propeller) are MuJoCo
first-order filter actuators with zero gain, saturated by their ctrlrange and
integrated by the same integrator.

Public state accessors return NED/FRD quantities; the MuJoCo frames (NWU/FLU)
never leave this module and frames.py.
"""

from __future__ import annotations

import contextlib
import dataclasses
import weakref
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from auvsim import frames, mujoco_c
from auvsim.dynamics import passive_callback, stepper
from auvsim.dynamics.hydrodynamics import HydroModel
from auvsim.dynamics.kernel import first_bad_vehicle, forcing, kernel_params, slew_fins
from auvsim.dynamics.passive_callback import Captured, ForcingArrays
from auvsim.environment.current import CurrentConfig, OceanCurrent
from auvsim.environment.seabed import Seabed, SeabedConfig
from auvsim.environment.waves import WaveConfig, WaveField, WaveStep, wave_step
from auvsim.frames_jit import mj_kinematics
from auvsim.vehicles.loader import Vehicle, load_vehicle

ACTUATORS = ("rudder", "stern_planes", "propeller")
#: MuJoCo features the world's model disables (its <option><flag> names)
DISABLED_MUJOCO = ("contact", "constraint", "frictionloss", "damper")


def disabled_mujoco_bits() -> int:
    """DISABLED_MUJOCO as MuJoCo's mjtDisableBit mask (what mjModel.opt.disableflags holds)."""
    return sum(int(getattr(mujoco.mjtDisableBit, f"mjDSBL_{name.upper()}")) for name in DISABLED_MUJOCO)


_SIGN_33 = np.outer(frames.FLIP, frames.FLIP)  # C_nb = T R_mj T elementwise


# MuJoCo's passive callback is process-global. The compiled one
# (auvsim.dynamics.passive_callback, the default) serves the World that installed it;
# the Python dispatcher (callback="python") serves every World, looked up by the address
# of the model being stepped.
_WORLDS: "weakref.WeakValueDictionary[int, World]" = weakref.WeakValueDictionary()


def _dispatch_passive(m, d):
    world = _WORLDS.get(m._address)
    if world is not None and world.data is d:
        world._passive(m, d)


@contextlib.contextmanager
def _passive_callback():
    """Install the dispatcher only while a World steps: MuJoCo also calls the global
    callback while compiling models, which the Python bindings cannot wrap."""
    previous = mujoco.get_mjcb_passive()
    mujoco.set_mjcb_passive(_dispatch_passive)
    try:
        yield
    finally:
        mujoco.set_mjcb_passive(previous)


class SimulationDiverged(RuntimeError):
    """The state of a vehicle became non-finite or physically absurd: `vehicle` is its index in
    the world, `detail` the time and state ("diverged at t = ... s: ..."), `label` how a caller
    names it (for example its trajectory id; default "vehicle N")."""

    def __init__(self, vehicle: int, detail: str, label: str | None = None):
        super().__init__(vehicle, detail, label)  # all in args, so that it pickles across processes
        self.vehicle, self.detail, self.label = vehicle, detail, label

    def __str__(self):
        return f"{self.label or f'vehicle {self.vehicle}'} {self.detail}"


@dataclasses.dataclass
class Evaluation:
    """One evaluation of the dynamics for all vehicles (arrays [N, ...], FRD/NED, SI)."""

    time_s: float
    C_nb: np.ndarray  # body FRD -> NED rotation [N, 3, 3]
    v_b: np.ndarray  # ground velocity in body FRD [m/s]
    w_b: np.ndarray  # angular rate in body FRD [rad/s]
    v_c_b: np.ndarray  # water velocity (ocean current + wave orbital velocity) in body FRD [m/s]
    act: np.ndarray  # actuator states: rudder [rad], stern planes [rad], propeller [rpm]
    nu_dot: np.ndarray  # d/dt [v_b, w_b] in body FRD [m/s^2, rad/s^2]


class World:
    """N vehicles of one type in one MuJoCo model.

    vehicle: a Vehicle or a name in models_xml/; n: number of vehicles;
    dt: step [s]; integrator: 'RK4' (default) or 'Euler'; currents: one
    CurrentConfig per vehicle (or one for all); current_seed: one seed, or one per
    vehicle (a vehicle's current then does not depend on the batch); seabed: a
    terrain.Seabed or SeabedConfig placed in the scene (for ray casting; vehicles
    never collide with it); waves: one WaveConfig per vehicle (or one for all;
    default calm) with wave_seed like current_seed; hydro=False turns the forcing
    off (benchmarks); callback: "compiled" (default, a numba cfunc MuJoCo calls
    directly; one thread at a time) or "python" (a Python callable; the same kernel,
    bit-identical, slower; use it for every World when several threads step Worlds);
    textured_seabed: a 10 m checker on the seabed for pictures (auvsim render).

    Within a step the water velocity and the wave wrench are held at their
    values at the middle of the step (time t + dt/2, position extrapolated by
    v·dt/2), which keeps the zero-order hold second-order accurate.
    """

    max_speed_mps = 30.0
    max_rate_rps = 30.0

    def __init__(
        self,
        vehicle: Vehicle | str,
        n: int = 1,
        dt: float = 0.01,
        integrator: str = "RK4",
        currents: list[CurrentConfig] | CurrentConfig | None = None,
        current_seed=0,
        seabed=None,
        hydro: bool = True,
        waves: list[WaveConfig] | WaveConfig | None = None,
        wave_seed=0,
        callback: str = "compiled",
        textured_seabed: bool = False,
    ):
        self._textured_seabed = bool(textured_seabed)  # a checker texture on the seabed, for pictures
        if callback not in ("compiled", "python"):
            raise ValueError(f"callback must be 'compiled' or 'python', got {callback!r}")
        self.callback = callback
        if isinstance(vehicle, str):
            vehicle = load_vehicle(vehicle)
        if int(n) < 1:
            raise ValueError(f"world needs n >= 1 vehicles, got {n}")
        if not (np.isfinite(dt) and 0 < dt <= 0.1):
            raise ValueError(f"world dt must be in (0, 0.1] s, got {dt}")
        self.vehicle = vehicle
        self.n = int(n)
        self.dt = float(dt)
        self.hydro_model = HydroModel(vehicle)
        if isinstance(seabed, SeabedConfig):
            seabed = Seabed(seabed)
        self.seabed: Seabed | None = seabed
        self.model = mujoco.MjModel.from_xml_string(self._build_xml(integrator))
        self.seabed_geom = -1
        if seabed is not None:
            self.seabed_geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "seabed")
            self.model.hfield_data[:] = seabed.normalized_elevation()
        self.data = mujoco.MjData(self.model)
        _WORLDS[self.model._address] = self
        self.current = OceanCurrent(self._per_vehicle(currents, CurrentConfig, "current"), seeds=current_seed)
        self.waves = WaveField(
            self._per_vehicle(waves, WaveConfig, "wave configuration"),
            seeds=wave_seed,
            gravity=vehicle.hydro["hydro_gravity"],
        )
        #: water velocity NED [N, 3] (m/s) the hydrodynamics see during the current step
        self.water_ned = self.current.v_ned.copy()
        self._wrench_total = np.zeros((self.n, 6))
        self._M_a = np.ascontiguousarray(self.hydro_model.M_a, dtype=float)
        self._r_b = np.asarray(self.hydro_model.r_b, dtype=float)
        self._m_disp = float(self.hydro_model.B / vehicle.hydro["hydro_gravity"])  # ρ∇ [kg]
        self.hydro_enabled = hydro
        self._kparams = kernel_params(self.hydro_model)
        self._external_wrench_b = np.zeros((self.n, 6))
        self._alloc_outputs()
        self._row = None  # the compiled callback's table row, built on first use
        self._advance_static = None  # World.advance's fixed arguments, built on first use
        self._installed = False
        # fin servo slew-rate limit [rad per step] (0: none); the fin commands then ramp
        # towards their targets before entering the first-order fin lag
        self._fin_step = np.deg2rad(self.vehicle.hydro.get("hydro_fin_rate_max_degps", 0.0)) * self.dt
        self._fin_target = np.zeros((self.n, 2))
        self.last_eval: Evaluation | None = None
        self._capture = False
        nq0 = self.model.jnt_qposadr[self._joint_ids[0]]
        nv0 = self.model.jnt_dofadr[self._joint_ids[0]]
        self._qpos_slice = slice(nq0, nq0 + 7 * self.n)
        self._qvel_slice = slice(nv0, nv0 + 6 * self.n)
        self.set_state()

    @property
    def external_wrench_b(self) -> np.ndarray:
        """Extra wrench on each vehicle [N, 6], FRD at CO [N, N m]: disturbances, tests. Assigning
        copies into the same buffer (the compiled callback holds its address)."""
        return self._external_wrench_b

    @external_wrench_b.setter
    def external_wrench_b(self, value):
        self._external_wrench_b[:] = value

    def stepping(self):
        """Context that keeps MuJoCo's passive callback on this World while it is entered, so steps
        and evaluations inside it do not install it each time (simulate.run steps inside one)."""
        return self._callback()

    def _callback(self):
        """Context in which MuJoCo's passive callback serves this World (a no-op when already in one:
        steps inside simulate.run's stepping block cost no generator)."""
        return contextlib.nullcontext() if self._installed else self._installing()

    @contextlib.contextmanager
    def _installing(self):
        self._installed = True
        try:
            with self._install():
                yield
        finally:
            self._installed = False

    def _install(self):
        if self.callback == "python":
            return _passive_callback()
        if self._row is None:
            water, wrench = self._forcing_inputs()
            d, qs, vs = self.data, self._qpos_slice, self._qvel_slice
            arrays = ForcingArrays(d.qpos[qs], d.qvel[vs], d.act, water, wrench, *self._kparams, d.qfrc_passive[vs])
            self._row = passive_callback.table_row(d, self.n, arrays, self._out, self._scratch)
        self._row[passive_callback.ENABLED] = int(self.hydro_enabled)
        return passive_callback.installed(self._row)

    def _forcing_inputs(self):
        """(water velocity NED [N, 3], extra wrench FRD [N, 6]) the kernel reads."""
        if self.waves.active:
            return self.water_ned, self._wrench_total
        return self.current.v_ned, self._external_wrench_b

    def _per_vehicle(self, configs, cls, what: str) -> list:
        """One configuration per vehicle from None (the default), one for all, or a list of N."""
        if configs is None:
            configs = cls()
        if isinstance(configs, cls):
            configs = [configs] * self.n
        if len(configs) != self.n:
            raise ValueError(f"need one {what} per vehicle ({self.n}), got {len(configs)}")
        return list(configs)

    # ------------------------------------------------------------ building
    def _build_xml(self, integrator: str) -> str:
        if integrator not in ("RK4", "Euler"):
            raise ValueError(f"integrator must be 'RK4' or 'Euler', got {integrator!r}")
        v = self.vehicle
        fin = v.fin_max_rad
        root = ET.Element("mujoco", model=f"auvsim_{v.name}_x{self.n}")
        ET.SubElement(root, "option", timestep=repr(self.dt), integrator=integrator, gravity="0 0 0")
        # what an AUV in open water never uses, skipped: contacts, the constraint solver, joint friction
        # loss and damping (the hydrodynamics are the passive callback's); the same trajectories to the
        # bit without them (tests/dynamics/test_stepper.py); mj_step of 20 vehicles 45.8 µs instead of
        # 51.6 (benchmarks/step_breakdown.py)
        ET.SubElement(root.find("option"), "flag", **dict.fromkeys(DISABLED_MUJOCO, "disable"))
        wb = ET.SubElement(root, "worldbody")
        if self.seabed is not None:
            asset_xml, geom_xml = self.seabed.mjcf(textured=self._textured_seabed)
            ET.SubElement(root, "asset").extend(ET.fromstring(f"<asset>{asset_xml}</asset>"))
            wb.append(ET.fromstring(geom_xml))
        act = ET.SubElement(root, "actuator")
        template = ET.fromstring(v.body_xml)
        h = v.hydro
        limits = {
            "rudder": (fin, h["hydro_fin_time_constant"]),
            "stern_planes": (fin, h["hydro_fin_time_constant"]),
            "propeller": (v.max_rpm, h["hydro_prop_time_constant"]),
        }
        for i in range(self.n):
            body = ET.fromstring(ET.tostring(template))
            for el in body.iter():
                if el.get("name"):
                    el.set("name", f"v{i}/{el.get('name')}")
            body.set("name", f"v{i}")
            body.set("pos", f"0 {-5.0 * i} 0")  # spread for viewing; reset by set_state
            for el in body.iter("geom"):
                el.set("contype", "0")
                el.set("conaffinity", "0")
            body.insert(0, ET.Element("freejoint", name=f"v{i}/root"))
            wb.append(body)
            for a in ACTUATORS:
                lim, tau = limits[a]
                ET.SubElement(
                    act,
                    "general",
                    name=f"v{i}/{a}",
                    joint=f"v{i}/root",
                    dyntype="filter",
                    dynprm=repr(float(tau)),
                    gainprm="0",
                    biasprm="0 0 0",
                    gear="0 0 0 0 0 0",
                    ctrllimited="true",
                    ctrlrange=f"{-float(lim)!r} {float(lim)!r}",
                )
        self._joint_names = [f"v{i}/root" for i in range(self.n)]
        return ET.tostring(root, encoding="unicode")

    @property
    def _joint_ids(self):
        return [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, nm) for nm in self._joint_names]

    # ------------------------------------------------------------ state I/O
    @property
    def time(self) -> float:
        return float(self.data.time)

    def set_state(self, pos_ned=None, q_nb=None, v_b=None, w_b=None, act=None, time: float = 0.0):
        """Set the state of all vehicles: NED position [m], quaternion body->NED,
        body velocity FRD [m/s], body rate FRD [rad/s], actuator states; arrays [N, k]
        or broadcastable. Unspecified parts are zero (level, at rest)."""
        n = self.n
        pos = np.broadcast_to(np.zeros(3) if pos_ned is None else pos_ned, (n, 3))
        q = np.broadcast_to(np.array([1.0, 0, 0, 0]) if q_nb is None else q_nb, (n, 4))
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        vb = np.broadcast_to(np.zeros(3) if v_b is None else v_b, (n, 3))
        wb = np.broadcast_to(np.zeros(3) if w_b is None else w_b, (n, 3))
        a = np.broadcast_to(np.zeros(3) if act is None else act, (n, 3))
        d = self.data
        mujoco.mj_resetData(self.model, d)
        qpos = d.qpos[self._qpos_slice].reshape(n, 7)
        qvel = d.qvel[self._qvel_slice].reshape(n, 6)
        qpos[:, :3] = frames.ned_to_mj(pos)
        qpos[:, 3:] = frames.quat_nb_to_mj(q)
        C_nb = frames.quat_to_rotmat(q)
        qvel[:, :3] = frames.ned_to_mj(frames.apply(C_nb, vb))
        qvel[:, 3:] = frames.ned_to_mj(wb)
        d.act[:] = np.asarray(a, float).reshape(-1)
        d.ctrl[:] = d.act
        self._fin_target[:] = d.act.reshape(n, 3)[:, :2]
        d.time = time
        if self.waves.active:
            self._update_waves()
        with self._callback():
            mujoco.mj_forward(self.model, d)

    def set_controls(self, rudder_rad, stern_rad, rpm):
        """Actuator commands for all vehicles (scalars or [N]); saturated by the model limits.
        With a fin rate limit (hydro_fin_rate_max_degps) the fin inputs move towards these
        commands at that rate, step by step, before the first-order fin lag."""
        c = self.data.ctrl.reshape(self.n, 3)
        if self._fin_step > 0:
            fin = self.vehicle.fin_max_rad
            self._fin_target[:, 0] = np.clip(rudder_rad, -fin, fin)
            self._fin_target[:, 1] = np.clip(stern_rad, -fin, fin)
        else:
            c[:, 0] = rudder_rad
            c[:, 1] = stern_rad
        c[:, 2] = rpm

    @property
    def controls(self) -> np.ndarray:
        """Commanded actuator inputs [N, 3]: rudder [rad], stern planes [rad], propeller [rpm]."""
        c = self.data.ctrl.reshape(self.n, 3).copy()
        if self._fin_step > 0:
            c[:, :2] = self._fin_target
        return c

    @property
    def actuator_states(self) -> np.ndarray:
        """Actuator states [N, 3]: rudder [rad], stern planes [rad], propeller [rpm]."""
        return self.data.act.reshape(self.n, 3).copy()

    def pose(self):
        """(pos_ned [N,3] m, q_nb [N,4]) — cheaper than kinematics()."""
        qpos = self.data.qpos[self._qpos_slice].reshape(self.n, 7)
        return frames.mj_to_ned(qpos[:, :3]), frames.quat_mj_to_nb(qpos[:, 3:])

    def kinematics(self):
        """(pos_ned [N,3] m, q_nb [N,4], C_nb [N,3,3], v_b FRD [N,3] m/s, w_b FRD [N,3] rad/s); new
        arrays, compiled (frames_jit.mj_kinematics, bit-identical to kinematics_numpy)."""
        n = self.n
        out = (np.empty((n, 3)), np.empty((n, 4)), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)))
        mj_kinematics(self.data.qpos[self._qpos_slice], self.data.qvel[self._qvel_slice], *out)
        return out

    def kinematics_numpy(self):
        """`kinematics` in numpy with frames.py (the reference the compiled one is tested against)."""
        qpos = self.data.qpos[self._qpos_slice].reshape(self.n, 7)
        qvel = self.data.qvel[self._qvel_slice].reshape(self.n, 6)
        q_mj = qpos[:, 3:]
        R_mj = frames.quat_to_rotmat(q_mj)
        C_nb = R_mj * _SIGN_33
        v_b = frames.apply_T(R_mj, qvel[:, :3]) * frames.FLIP
        w_b = qvel[:, 3:] * frames.FLIP
        return (frames.mj_to_ned(qpos[:, :3]), frames.quat_mj_to_nb(q_mj), C_nb, v_b, w_b)

    def mujoco_nu_dot(self) -> np.ndarray:
        """ν̇ [N, 6] FRD as MuJoCo's own rigid-body solve produced it (from qacc, after
        mj_forward or a step): v̇_b = C_nbᵀ a_NED − ω × v_b, ω̇_b. For cross-checks."""
        qacc = self.data.qacc[self._qvel_slice].reshape(self.n, 6)
        _, _, C_nb, v_b, w_b = self.kinematics()
        a_ned = frames.mj_to_ned(qacc[:, :3])
        out = np.empty((self.n, 6))
        out[:, :3] = frames.apply_T(C_nb, a_ned) - frames.cross(w_b, v_b)
        out[:, 3:] = qacc[:, 3:] * frames.FLIP
        return out

    # ------------------------------------------------------------ dynamics
    def _alloc_outputs(self):
        n = self.n
        self._out = Captured(
            np.empty((n, 6)), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        )
        self._scratch = Captured(*(np.empty_like(a) for a in self._out))

    def _evaluation(self, time_s: float, act: np.ndarray, copy_act: bool = True) -> Evaluation:
        nu_dot, C_nb, v_b, w_b, v_c_b = (x.copy() for x in self._out)
        act = act.reshape(self.n, 3)
        return Evaluation(time_s, C_nb, v_b, w_b, v_c_b, act.copy() if copy_act else act, nu_dot)

    def _passive(self, m, d):
        """Passive-force callback: add the hydrodynamic wrench of all vehicles (one kernel call)."""
        if not self.hydro_enabled:
            return
        act = d.act
        water, wrench = self._forcing_inputs()
        forcing(
            d.qpos[self._qpos_slice],
            d.qvel[self._qvel_slice],
            act,
            water,
            wrench,
            *self._kparams,
            d.qfrc_passive[self._qvel_slice],
            *self._out,
        )
        if self._capture:
            self.last_eval = self._evaluation(float(d.time), act)
            self._capture = False

    def evaluate(self) -> Evaluation:
        """Evaluate the dynamics at the current state (mj_forward) and return it."""
        if self.waves.active:
            self._update_waves()
        if self.callback == "python":
            self._capture = True
            with _passive_callback():
                mujoco.mj_forward(self.model, self.data)
            return self.last_eval
        with self._callback():
            passive_callback.request_capture()
            mujoco.mj_forward(self.model, self.data)
        self.last_eval = self._evaluation(self.time, self.data.act) if self.hydro_enabled else None
        return self.last_eval

    def step(self, n_steps: int = 1, capture: bool = False) -> None:
        """Advance all vehicles by n_steps * dt. With capture, `last_eval` holds the
        dynamics evaluated at the state before the last step (its first RK4 stage)."""
        m, d = self.model, self.data
        compiled_capture = capture and self.callback == "compiled"
        with self._callback():
            for _ in range(n_steps):
                self._capture = capture and not compiled_capture  # the Python callback captures itself
                self.current.step(self.dt)
                if self.waves.active:
                    self._update_waves()
                if self._fin_step > 0:
                    slew_fins(d.ctrl, self._fin_target, self._fin_step)
                if compiled_capture:
                    # the first RK4 stage evaluates the state before the step: keep its time and actuators
                    t0, act0 = float(d.time), d.act.copy()
                    passive_callback.request_capture()
                mujoco.mj_step(m, d)
                if compiled_capture and self.hydro_enabled:
                    self.last_eval = self._evaluation(t0, act0, copy_act=False)
                self._check()

    @property
    def can_advance(self) -> bool:
        """Whether `advance` can step this World (the compiled callback, forcing on)."""
        return self.callback == "compiled" and self.hydro_enabled

    def advance(self, n_steps: int, truth_rows, truth: tuple, tap_rows, taps: tuple) -> None:
        """`step` n_steps times in one compiled call (auvsim.dynamics.stepper), inside `stepping()`.
        Step j captures the dynamics where truth_rows[j] or a tap_rows[m, j] is >= 0 and writes, at
        that row, the state before the step into `truth` (time [K], pos_ned [K,N,3], q_nb [K,N,4],
        v_b, w_b, v_c_b [K,N,3], ν̇ [K,N,6], actuators, commands [K,N,3]) and into tap m of `taps`
        (time [K], pos_ned [K,N,3], ν̇ [K,N,6], v_b, w_b [K,N,3], C_nb's third row [K,N,3], C_nb
        [K,N,3,3]; a field of length 0 is not kept). Bit-identical to `step` with `pose`, `controls` and
        `last_eval` read before and after each step. Raises SimulationDiverged like `step`."""
        truth_rows = np.asarray(truth_rows, np.int64)
        if truth_rows.shape != (n_steps,):
            raise ValueError(f"World.advance: need {n_steps} truth rows and {n_steps} rows per tap")
        self.advancer(truth_rows, truth, tap_rows, taps)(0, n_steps)

    def advancer(self, truth_rows, truth: tuple, tap_rows, taps: tuple) -> stepper.Advancer:
        """`advance` over a plan of steps: the rows of every step (truth_rows [K], tap_rows [taps, K])
        and the buffers, checked once; advancer(j0, j1) then steps j0..j1-1 of the plan (simulate.run
        calls it between the controller's steps, with no per-call checks to pay)."""
        if not self.can_advance:
            raise RuntimeError("World.advance needs callback='compiled' and the forcing on")
        if not self._installed:
            raise RuntimeError("World.advance runs inside World.stepping()")
        return stepper.Advancer(self, truth_rows, truth, tap_rows, taps)

    def _advance_args(self) -> stepper.StepWorld:
        """advance's arguments that stay the same for the World's life (fixed-address arrays), built once."""
        if self._advance_static is None:
            d, f = self.data, self.waves
            self._advance_static = stepper.StepWorld(
                call=stepper.StepCall(mujoco_c.address("mj_step"), self.model._address, d._address),
                mj=stepper.MuJoCoArrays(d.qpos[self._qpos_slice], d.qvel[self._qvel_slice], d.ctrl, d.act),
                table=passive_callback.TABLE,
                waves=WaveStep(
                    f.active,
                    f.amp_m,
                    f.omega,
                    f.k,
                    f.dir_ne,
                    f.phase,
                    f.tracks,
                    self._M_a,
                    self._m_disp,
                    self._r_b,
                    self._external_wrench_b,
                    self.water_ned,
                    self._wrench_total,
                ),  # fmt: skip
                fin_step=float(self._fin_step),
                fin_target=self._fin_target,
                dt=float(self.dt),
                out=self._out,
            )
        return self._advance_static

    def _update_waves(self):
        """Water velocity and wave wrench for the coming step, at its middle (see class doc);
        compiled (waves.wave_step_kernel), equal to the numpy WaveField.kinematics + wave_wrench."""
        half = 0.5 * self.dt
        qpos, qvel = self.data.qpos[self._qpos_slice], self.data.qvel[self._qvel_slice]
        wave_step(qpos, qvel, self.time + half, half, self._advance_args().waves, self.current.v_ned)

    def _check(self):
        i = first_bad_vehicle(
            self.data.qpos[self._qpos_slice],
            self.data.qvel[self._qvel_slice],
            self.max_speed_mps**2,
            self.max_rate_rps**2,
        )
        if i >= 0:
            pos, _, C, v_b, w_b = self.kinematics()
            eul = np.rad2deg(frames.rotmat_to_euler(C[i]))
            raise SimulationDiverged(
                i,
                f"diverged at t = {self.time:.3f} s: pos_ned = {pos[i]} m, "
                f"euler_deg = {eul}, v_b = {v_b[i]} m/s, w_b = {w_b[i]} rad/s, "
                f"actuators = {self.data.act.reshape(self.n, 3)[i]}",
            )
