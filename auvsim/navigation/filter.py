"""INS/DVL/depth navigation: strapdown mechanisation and a 15-state error-state EKF with outage modes.

World as simulated: flat-Earth NED, no Earth rotation, constant gravity g along +z
(auvsim.dynamics.world). Navigation state: position p [m] and velocity v [m/s] in NED, attitude
C_nb (body FRD -> NED), accelerometer and gyro biases b_a [m/s²], b_g [rad/s] (body FRD).

Mechanisation (IMU samples k, k+1 at interval h, trapezoidal, second order):
    ω̄ = (ω_k + ω_k+1)/2 − b_g,  C ← C · exp([ω̄ h ×] + coning (ω_k × ω_k+1) h²/12)
    a_k = C_k (f_k − b_a) + g,  v ← v + h (a_k + a_k+1)/2,  p ← p + h (v_k + v_k+1)/2
Errors (Groves ch. 14, psi-angle form): C_true = (I + [ψ×]) C_est, δv = v_true − v_est,
    δp' = δv,  δv' = −[(C f)×] ψ − C δb_a,  ψ' = −C δb_g,  δb' = w_b (random walk).
Measurements (each a function of the state, linearised at the estimate):
    DVL beam i (valid beams only, so 1-2 beams still help):  y_i = b_iᵀ C_bdᵀ (C_nbᵀ v + ω × r_dvl)
    depth:  z = p_z + (C_nb r_depth)_z
    heading (a compass or gyrocompass, where given): ψ = atan2(C_nb[1,0], C_nb[0,0])
    bridge (outage mode): the body velocity's change since the outage start, the integral of an
        estimator's acceleration, as a pseudo-measurement of C_nbᵀ v − C_nb0ᵀ v0 against a stochastic
        clone of the velocity and attitude at the start (NavConfig.bridge_clone; without it, the
        filter's velocity at the start plus that change as a measurement of C_nbᵀ v); the n-th of an
        outage with its σ·√n (the bridged velocities share one integral's errors; bridge_correlated)
    accel_update (outage mode): the estimated vdot_b as a measurement of
        (f − b_a) + C_nbᵀ g − ω × C_nbᵀ v, with the estimator's rollout σ_a(τ) where it has one
        (its windows then hold its own output), counted as correlated like the bridge
Modes during a DVL outage: "ins_only" (no DVL), "bridge", "accel_update"; outside an outage
every mode uses the DVL beams. Without an outage (normal operation): "dvl_aided" (beams and depth
only) or "accel_update", which adds the estimator's vdot_b from the last DVL velocities as a
measurement at every ping (Levy & Klein's setting), with the estimator's own σ, predicted at the
time the estimate holds where its lag is given (run_filter accel_lag_s; navigation.timing).
Consistency gate: a pseudo-measurement (bridge, accel_update) whose normalised innovation square
exceeds NavConfig.innovation_gate (χ² of 3 degrees of freedom) is not applied, so an estimate the
filter's covariance finds implausible leaves the INS as it is (counted in `rejected`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from auvsim import frames
from auvsim.navigation import ekf_update, strapdown
from auvsim.navigation.rollout import RolloutSigma, regime_feature

MODES = ("ins_only", "bridge", "accel_update", "dvl_aided")
#: χ² of 3 degrees of freedom at 99.9 %: the default consistency gate of a pseudo-measurement
CHI2_3DOF_999 = 16.27
I3 = np.eye(3)
#: the rotation of an interval from the rate samples: "fourth_order" (with the neighbouring samples,
#: strapdown.py) or "trapezoid" (its error h²/12 · Δω̇, tilted by g, the largest mechanisation error
#: at 100 Hz; tests/navigation shows what the neighbours buy)
ROTATION_RULE = "fourth_order"
_NONE3 = np.zeros((0, 3))
_NONE15, _NONE66, _NONE33 = np.zeros((0, 15)), np.zeros((0, 6, 6)), np.zeros((0, 3, 3))
_NO_CLONE_V, _NO_CLONE_C = np.zeros(3), np.zeros((3, 3))  # ekf_update.update ignores them with 15 states
#: propagate_run's record when none is kept
NO_RECORD = (_NONE3, _NONE3, _NONE15, _NONE66, _NONE33)


@dataclasses.dataclass(frozen=True)
class ImuRun:
    """One vehicle's IMU samples for the strapdown propagation: time t [K] s, specific force f and rate
    w [K, 3] (body FRD, m/s², rad/s), and, where the IMU gives them, its increments dtheta, dv [K, 3]
    (row k: the interval ending at sample k), used instead of the samples."""

    t: np.ndarray
    f: np.ndarray
    w: np.ndarray
    dtheta: np.ndarray
    dv: np.ndarray
    increments: bool

    @classmethod
    def of(cls, t, f=None, w=None, dtheta=None, dv=None) -> "ImuRun":
        def arr(x):
            return _NONE3 if x is None else np.ascontiguousarray(x, float)

        inc = dtheta is not None
        return cls(np.ascontiguousarray(t, float), arr(f), arr(w), arr(dtheta), arr(dv), inc)


class NavigationError(ValueError):
    """Input the filter cannot run on; the message names the field or option."""


def skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def depth_row(C: np.ndarray, lever: np.ndarray) -> tuple[float, np.ndarray]:
    """The depth offset (C_nb r)_z [m] of a sensor at the lever arm r (body FRD) and its derivative by
    the attitude error ψ [3] (C_true = (I + [ψ×]) C: ψ × C r, whose z row is (C r)_y ψ_x − (C r)_x ψ_y)."""
    r = C @ lever
    return float(r[2]), np.array([r[1], -r[0], 0.0])


def heading_row(C: np.ndarray) -> tuple[float, np.ndarray]:
    """The yaw [rad] of C_nb (atan2(C10, C00): from north towards east) and its derivative by the
    attitude error ψ [3] (C_true = (I + [ψ×]) C): ψ_z − C20 (C00 ψ_x + C10 ψ_y) / (C00² + C10²)."""
    d = C[0, 0] ** 2 + C[1, 0] ** 2
    return float(np.arctan2(C[1, 0], C[0, 0])), np.array([-C[2, 0] * C[0, 0] / d, -C[2, 0] * C[1, 0] / d, 1.0])


@dataclasses.dataclass
class NavConfig:
    """Filter tuning, SI units. Noise densities from the IMU figures (auvsim.sensors.imu): σ_white² · dt."""

    gravity: float = 9.81
    accel_noise: float = 1e-3  # white accelerometer noise σ at the IMU rate [m/s²]
    gyro_noise: float = 1e-5  # white gyro noise σ at the IMU rate [rad/s]
    accel_bias_rw: float = 1e-6  # bias random-walk density [m/s² /√s]
    gyro_bias_rw: float = 1e-8  # [rad/s /√s]
    beam_sigma: float = 0.0141  # DVL per-beam σ [m/s]
    depth_sigma: float = 0.05  # [m]
    bridge_sigma0: float = 0.02  # bridge pseudo-measurement σ at the outage start [m/s]
    bridge_sigma_rate: float = 0.03  # its growth per second of outage [m/s / s]: a typical estimator's
    #                                    acceleration RMSE on sea data (docs/main_job.md)
    bridge_sigma_rate_truth: float = 0.002  # the same for the true acceleration (integration error only)
    #: the bridged velocities of an outage are one integral of the same estimates, so their errors are
    #: shared: the n-th is applied with σ·√n, and all n together carry no more information than one
    #: (as for fully correlated measurements; False: each as if independent, which over-counts them)
    bridge_correlated: bool = True
    #: the bridge as a measurement of the body velocity's change since the outage start, against a
    #: stochastic clone of the filter's velocity and attitude errors there (ErrorStateEKF.clone_velocity):
    #: the bridge starts from the filter's own velocity, so its error shares the filter's error at the
    #: start, and an absolute velocity measurement (False) counts that error as new information
    bridge_clone: bool = True
    accel_sigma: float = 0.03  # accel_update measurement σ [m/s²]
    innovation_gate: float | None = CHI2_3DOF_999  # NIS above which a pseudo-measurement is refused; None: off
    p0_pos: float = 0.1
    p0_vel: float = 0.05
    p0_att: float = np.deg2rad(0.05)
    p0_ba: float = 5e-4
    p0_bg: float = 1e-7
    dvl_beams_b: np.ndarray = None  # [4, 3] beam unit vectors in body FRD (C_bd b_i)
    dvl_lever_m: np.ndarray = None  # [3] body FRD
    depth_lever_m: np.ndarray = None


class ErrorStateEKF:
    """One vehicle's INS with an error-state EKF (module doc). State order: δp, δv, ψ, δb_a, δb_g."""

    def __init__(self, cfg: NavConfig, p0, v0, C0):
        self.cfg = cfg
        self.p, self.v, self.C = np.array(p0, float), np.array(v0, float), np.array(C0, float)
        self.ba, self.bg = np.zeros(3), np.zeros(3)
        self.P = np.diag(
            np.r_[
                np.full(3, cfg.p0_pos**2),
                np.full(3, cfg.p0_vel**2),
                np.full(3, cfg.p0_att**2),
                np.full(3, cfg.p0_ba**2),
                np.full(3, cfg.p0_bg**2),
            ]
        )
        self.g = np.array([0.0, 0.0, cfg.gravity])
        self.rejected = 0  # pseudo-measurements refused by the consistency gate
        self.v0 = self.C0 = None  # the cloned velocity and attitude (clone_velocity), or None

    # ------------------------------------------------------------ stochastic cloning
    def clone_velocity(self) -> None:
        """Append a copy of the velocity and attitude errors (δv, ψ) to the state: 21 states, the clones
        fully correlated with the originals, with no dynamics and no noise (Roumeliotis & Burdick 2002).
        Measurements of the velocity's change since now (update_velocity_change) then relate the
        present state to the clone, and updates correct the cloned estimates too."""
        P = self.P[:15, :15]
        S = np.zeros((6, 15))
        S[:, 3:9] = np.eye(6)
        self.P = np.block([[P, P @ S.T], [S @ P, S @ P @ S.T]])
        self.v0, self.C0 = self.v.copy(), self.C.copy()

    def drop_clone(self) -> None:
        """Back to the 15 states (marginalising the clones out of a Gaussian: drop their rows)."""
        self.P = np.ascontiguousarray(self.P[:15, :15])
        self.v0 = self.C0 = None

    # ------------------------------------------------------------ propagation
    def propagate_run(self, imu: "ImuRun", k0: int, k1: int, rec: tuple = NO_RECORD) -> None:
        """Mechanise from IMU sample k0 to k1 and propagate P (strapdown.propagate_run, the module
        doc's equations), writing rows k0+1..k1 of rec (positions, velocities [K, 3] NED, P diagonals
        [K, 15], position-velocity blocks of P [K, 6, 6], attitudes C_nb [K, 3, 3]; length 0: not kept)."""
        c = self.cfg
        noise = np.array([c.accel_noise, c.gyro_noise, c.accel_bias_rw, c.gyro_bias_rw])
        strapdown.propagate_run(
            k0, k1, imu.t, imu.f, imu.w, imu.dtheta, imu.dv, imu.increments, ROTATION_RULE == "fourth_order",
            self.g, noise, self.p, self.v, self.C, self.ba, self.bg, self.P, rec,
        )  # fmt: skip

    # ------------------------------------------------------------ updates
    def _update(self, r: np.ndarray, H: np.ndarray, R: np.ndarray, gate: float | None = None) -> float:
        """EKF update with innovation r (compiled: navigation.ekf_update); returns the innovation's
        normalised square (NIS). With a gate, an innovation whose NIS exceeds it is not applied
        (counted in `rejected`). H may leave out the clones' columns (a measurement of the 15 states)."""
        clone = self.v0 is not None
        nis, applied = ekf_update.update(
            self.P, np.ascontiguousarray(H, float), np.ascontiguousarray(R, float), np.ascontiguousarray(r, float),
            -1.0 if gate is None else float(gate), self.p, self.v, self.C, self.ba, self.bg,
            self.v0 if clone else _NO_CLONE_V, self.C0 if clone else _NO_CLONE_C,
        )  # fmt: skip
        if not applied:
            self.rejected += 1
        return float(nis)

    def _body_velocity_rows(self, w_meas, lever):
        """v_dvl-in-body = C^T v + ω × r and its Jacobian [3, 15]."""
        Ct = self.C.T
        w = w_meas - self.bg
        vb = Ct @ self.v + np.cross(w, lever)
        H = np.zeros((3, 15))
        H[:, 3:6] = Ct
        H[:, 6:9] = Ct @ skew(self.v)
        H[:, 12:15] = skew(lever)
        return vb, H

    def update_beams(self, y: np.ndarray, valid: np.ndarray, w_meas) -> float:
        """DVL beam velocities y [4] (vehicle velocity along each beam, m/s); valid beams only."""
        if not valid.any():
            return np.nan
        c = self.cfg
        vb, Hb = self._body_velocity_rows(w_meas, c.dvl_lever_m)
        B = c.dvl_beams_b[valid]
        return self._update(y[valid] - B @ vb, B @ Hb, np.eye(int(valid.sum())) * c.beam_sigma**2)

    def update_depth(self, z: float) -> float:
        """A depth sample z [m] of the sensor at depth_lever_m (body FRD)."""
        offset, h = depth_row(self.C, self.cfg.depth_lever_m)
        H = np.zeros((1, 15))
        H[0, 2] = 1.0
        H[0, 6:9] = h
        return self._update(np.array([z - (self.p[2] + offset)]), H, np.array([[self.cfg.depth_sigma**2]]))

    def update_heading(self, psi: float, sigma: float) -> float:
        """A heading reference psi [rad] (a gyrocompass or a magnetic compass) with σ [rad]."""
        yaw, h = heading_row(self.C)
        H = np.zeros((1, 15))
        H[0, 6:9] = h
        return self._update(np.array([frames.wrap_angle(psi - yaw)]), H, np.eye(1) * sigma**2)

    def update_body_velocity(self, v_b: np.ndarray, sigma: float) -> float:
        """A pseudo-measurement of the body-frame velocity of the body origin (bridge mode)."""
        Ct = self.C.T
        H = np.zeros((3, 15))
        H[:, 3:6] = Ct
        H[:, 6:9] = Ct @ skew(self.v)
        return self._update(v_b - Ct @ self.v, H, np.eye(3) * sigma**2, self.cfg.innovation_gate)

    def update_velocity_change(self, dv_b: np.ndarray, sigma: float) -> float:
        """A pseudo-measurement of the change of the body-frame velocity since the clone (bridge mode):
        dv_b = C_nbᵀ v − C_nb0ᵀ v0, linearised in both the present and the cloned errors."""
        if self.v0 is None:
            raise NavigationError("update_velocity_change needs a clone (clone_velocity)")
        Ct, C0t = self.C.T, self.C0.T
        H = np.zeros((3, 21))
        H[:, 3:6] = Ct
        H[:, 6:9] = Ct @ skew(self.v)
        H[:, 15:18] = -C0t
        H[:, 18:21] = -C0t @ skew(self.v0)
        r = dv_b - (Ct @ self.v - C0t @ self.v0)
        return self._update(r, H, np.eye(3) * sigma**2, self.cfg.innovation_gate)

    def update_vdot(self, a_b: np.ndarray, f_meas, w_meas, sigma: float, C=None, v=None) -> float:
        """The estimated vdot_b [3] as a measurement (accel_update mode). Its prediction uses one IMU
        sample, so R adds that sample's white noise (accelerometer, and gyro times |v_b|) to the
        estimator's σ². C, v: the attitude C_nb and NED velocity [m/s] at that sample where it is an
        earlier one (a delayed estimate, run_filter's accel_lag_s), else the present ones; the error
        state is taken as unchanged since then (its tilt, bias and velocity errors vary over minutes)."""
        C = self.C if C is None else C
        v = self.v if v is None else v
        Ct = C.T
        w = w_meas - self.bg
        vb = Ct @ v
        pred = (f_meas - self.ba) + Ct @ self.g - np.cross(w, vb)
        H = np.zeros((3, 15))
        H[:, 3:6] = -skew(w) @ Ct
        H[:, 6:9] = Ct @ skew(self.g) - skew(w) @ Ct @ skew(v)
        H[:, 9:12] = -I3
        H[:, 12:15] = -skew(vb)
        var = sigma**2 + self.cfg.accel_noise**2 + (self.cfg.gyro_noise * np.linalg.norm(vb)) ** 2
        return self._update(a_b - pred, H, np.eye(3) * var, self.cfg.innovation_gate)


def mechanise(t, f, w, p0, v0, C0, gravity: float = 9.81, dtheta=None, dv=None):
    """Pure strapdown INS (no filter, zero biases): positions [K, 3], velocities [K, 3], C [K, 3, 3].
    From the rate and specific-force samples w, f [K, 3], or, when given, from the IMU's increments
    dtheta, dv [K, 3] (row k: the interval ending at sample k; auvsim.sensors.imu)."""
    nav = ErrorStateEKF(NavConfig(gravity=gravity), p0, v0, C0)
    K = len(t)
    P, V, Cs = np.empty((K, 3)), np.empty((K, 3)), np.empty((K, 3, 3))
    P[0], V[0], Cs[0] = nav.p, nav.v, nav.C
    nav.propagate_run(ImuRun.of(t, f, w, dtheta, dv), 0, K - 1, (P, V, _NONE15, _NONE66, Cs))
    return P, V, Cs


def _check_rates(t_imu, dt_expected=None):
    d = np.diff(t_imu)
    if len(d) == 0 or np.any(d <= 0):
        raise NavigationError("imu/time_s: fewer than 2 samples or not increasing")
    return float(np.median(d))


def run_filter(
    traj: dict,
    cfg: NavConfig,
    outage: tuple | None = None,
    mode: str = "ins_only",
    estimator=None,
    window: int = 4,
    label_truth: np.ndarray | None = None,
    stop_s: float | None = None,
    accel_sigma: float | None = None,
    initial_error: tuple | None = None,
    heading: tuple | None = None,
    bridge_sigma_rate: float | None = None,
    bridge_sigma=None,
    hold_sigma=None,
    accel_lag_s: float | None = None,
) -> dict:
    """Run the EKF over one trajectory's imu, dvl and depth groups (arrays of one vehicle).

    outage (start_s, end_s): no DVL data inside; mode: what replaces it (module doc).
    estimator: callable(X [M, N, 3], t [M, N], valid [M, N]) -> (a [M, 3], ok [M]) giving vdot_b
    from DVL windows (auvsim.estimation.interface interface); label_truth: [J, 3] true vdot_b at the pings
    (the `truth` estimator). accel_sigma: the σ of the estimator's vdot_b [m/s²] (its own error
    statistics; default NavConfig.accel_sigma); bridge_sigma_rate: the growth of the bridge's σ per
    second of outage [m/s / s] (default NavConfig's, of an estimator or of the truth); bridge_sigma: a
    callable τ [s since the last measured ping before the outage, as the rollout's starts count it]
    -> σ [m/s] that replaces that linear growth (the
    estimator's measured rollout error, navigation.rollout.RolloutSigma, read in the amplitude bin
    of the last measured window before the outage, whose acceleration table also sets the accel
    update's σ in the outage: outage_accel_sigma); hold_sigma: the same for
    the velocity held from the outage start (the zero predictor's rollout error): where it is the
    smaller at a time τ, the bridge applies the held velocity with that σ instead of the
    estimator's integral (counted in "bridge_held"). accel_lag_s: how long before its newest DVL
    sample the estimator's vdot_b holds [s], on windows of measured velocities (least squares over N
    pings at Δt: its window's centre, (N − 1) Δt / 2; a learned model: what its labels taught it;
    stress.navigation calibrates it). The accel update in normal operation then predicts vdot_b from
    the IMU sample and the filter's attitude and velocity of that time (ErrorStateEKF.update_vdot).
    In an outage the windows hold the estimator's own output, on which such a lag does not hold,
    and every estimate is taken as its ping's as before (its rollout σ measures that use). None:
    each estimate as the vdot_b of its ping, in normal operation too. initial_error
    (δv NED [m/s], δθ [rad], 3 each): the filter starts that far from the truth, its P0 covering
    it. heading (time_s [M], heading_rad [M], σ [rad]): a heading reference applied at its stamps
    (aiding.heading_reference), in an outage too (a compass is not the DVL). Returns time_s [K], pos_ned_m
    and vel_ned_mps [K, 3], the P diagonal [K, 15], the position-velocity block of P [K, 6, 6] at
    each IMU sample, the pseudo-measurements the consistency gate refused and the normalised
    innovation square of every accel update (accel_nis; χ² of 3 degrees of freedom where the
    estimate's σ is right) and each bridge update's DVL stamp [s], the body FRD velocity (its change
    since the clone, with bridge_clone) it applied [m/s, 3] and its σ(τ) before the √n of
    correlated counting [m/s] (bridge_log [n, 5]; navigation.scoring.bridge_z2 scores it)."""
    if mode not in MODES:
        raise NavigationError(f"mode {mode!r}: one of {list(MODES)}")
    if heading is not None:
        th, psi, sig = heading
        if np.shape(th) != np.shape(psi) or np.ndim(th) != 1 or np.any(np.diff(th) <= 0) or not sig > 0:
            raise NavigationError("heading: need increasing time_s [M], heading_rad [M] and a sigma > 0")
    if mode == "dvl_aided" and outage is not None:
        raise NavigationError("mode 'dvl_aided' is normal operation: give no outage")
    for g in ("imu", "dvl", "truth"):
        if g not in traj:
            raise NavigationError(f"the trajectory has no {g} group (navigation needs imu, dvl and truth)")
    imu, dvl, tr = traj["imu"], traj["dvl"], traj["truth"]
    t = imu["time_s"]
    _check_rates(t)
    if outage is not None:
        a, b = outage
        if not (t[0] <= a < b <= t[-1]):
            raise NavigationError(f"outage [{a:g}, {b:g}] s is not inside the run [{t[0]:g}, {t[-1]:g}] s")
    if mode in ("bridge", "accel_update") and estimator is None and label_truth is None:
        raise NavigationError(f"mode {mode!r} needs an estimator")
    if accel_lag_s is not None and not (np.isfinite(accel_lag_s) and accel_lag_s >= 0):
        raise NavigationError(f"accel_lag_s: must be None or a finite number >= 0, got {accel_lag_s!r}")
    f, w = imu["specific_force_mps2"], imu["angular_rate_radps"]
    # strapdown increments where the IMU gives them (imu.increments), else the samples
    incr = (imu["delta_angle_rad"], imu["delta_velocity_mps"]) if "delta_angle_rad" in imu else None
    k0 = int(np.searchsorted(tr["time_s"], t[0]))
    C0 = frames.quat_to_rotmat(tr["q_nb"][k0])
    v0 = C0 @ tr["v_b_mps"][k0]
    if initial_error is not None:
        dv, dth = (np.asarray(x, float) for x in initial_error)
        cfg = dataclasses.replace(
            cfg,
            p0_vel=max(cfg.p0_vel, float(np.abs(dv).max())),
            p0_att=max(cfg.p0_att, float(np.abs(dth).max())),
        )
        v0, C0 = v0 + dv, strapdown.exp_so3(dth) @ C0
    nav = ErrorStateEKF(cfg, tr["pos_ned_m"][k0], v0, C0)
    sig_a = cfg.accel_sigma if accel_sigma is None else float(accel_sigma)
    td, dvl_valid = dvl["time_s"], dvl["beam_valid"].astype(bool)  # stamps: what navigation knows
    beam_v = dvl["beam_velocity_mps"]
    v_body = dvl["velocity_body_mps"]
    lock = dvl["bottom_lock"].astype(bool)
    dep = traj.get("depth")
    K = len(t) if stop_s is None else int(np.searchsorted(t, stop_s, side="right"))
    P, V, Pd, Ppv = np.empty((K, 3)), np.empty((K, 3)), np.empty((K, 15)), np.empty((K, 6, 6))
    P[0], V[0], Pd[0], Ppv[0] = nav.p, nav.v, np.diag(nav.P), nav.P[:6, :6]
    delayed = mode == "accel_update" and outage is None and accel_lag_s is not None
    Cs = np.empty((K, 3, 3)) if delayed else _NONE33  # attitudes, for delayed estimates
    if delayed:
        Cs[0] = nav.C

    def sample_at(tq, k_now):
        """The IMU sample nearest tq [s], at most the present one k_now + 1 (None before the run)."""
        if tq < t[0]:
            return None
        kq = int(np.searchsorted(t, tq))
        if kq > 0 and (kq >= len(t) or tq - t[kq - 1] < t[kq] - tq):
            kq -= 1
        return min(kq, k_now + 1)

    def accel_update(a_hat, t_newest, k_now, sigma):
        """The accel update of an estimate whose window's newest sample is at t_newest: delayed, at
        the IMU sample nearest t_newest − accel_lag_s, with the filter's attitude and velocity
        recorded there; else at the present sample k_now + 1."""
        kq = sample_at(t_newest - accel_lag_s, k_now) if delayed else k_now + 1
        if kq is None:
            return
        past = (Cs[kq], V[kq]) if kq < k_now + 1 else (None, None)
        accel_nis.append(nav.update_vdot(a_hat, f[kq], w[kq], sigma, *past))

    j = int(np.searchsorted(td, t[0], side="right"))
    jd = 0 if dep is None else int(np.searchsorted(dep["time_s"], t[0], side="right"))
    from auvsim.estimation.interface import accepts_context

    takes_context = estimator is not None and accepts_context(getattr(estimator, "__self__", estimator))

    def in_out(s):
        return outage is not None and outage[0] <= s < outage[1]

    bridge_v, a_prev, t_prev, n_bridge, n_held, n_accel, amp0, t_meas = None, None, None, 0, 0, 0, None, None
    accel_nis = []  # the normalised innovation square of each accel update (refused ones too)
    bridge_log = []  # each bridge update: stamp [s], bridged body FRD velocity [m/s, 3], σ(τ) [m/s] before √n

    def sigma_at(s, tau):
        """A rollout σ at τ for the amplitude bin of the outage start (RolloutSigma), or s(τ)."""
        return s(tau, amp0) if isinstance(s, RolloutSigma) else s(tau)

    def outage_accel_sigma(tau, n):
        """The accel update's σ at τ into an outage, its n-th there: with a rollout table
        (bridge_sigma.accel) the larger of σ_a(τ) and accel_sigma, counted as correlated like the
        bridge (σ·√n, bridge_correlated): the windows hold the estimator's own output, so its
        errors persist; without one, accel_sigma as in normal operation."""
        s_roll = bridge_sigma.accel(tau, amp0) if isinstance(bridge_sigma, RolloutSigma) else np.nan
        if not np.isfinite(s_roll):
            return sig_a
        return max(s_roll, sig_a) * (np.sqrt(n) if cfg.bridge_correlated else 1.0)

    bridge_rate = cfg.bridge_sigma_rate_truth if label_truth is not None else cfg.bridge_sigma_rate
    if bridge_sigma_rate is not None:
        bridge_rate = float(bridge_sigma_rate)
    history_v, history_t = [], []
    imu_run = ImuRun.of(t, f, w, *(incr or (None, None)))
    t_dep = np.zeros(0) if dep is None else dep["time_s"]
    t_head = np.zeros(0) if heading is None else heading[0]
    jh = int(np.searchsorted(t_head, t[0], side="right"))
    k1 = 0
    while k1 < K - 1:
        # compiled up to the next IMU sample at which a DVL ping or a depth sample is due (stamp <= t + 1e-9)
        k0, k1 = k1, K - 1
        for stamps, i in ((td, j), (t_dep, jd), (t_head, jh)):
            if i < len(stamps):
                k1 = min(k1, max(k0 + 1, int(np.searchsorted(t, stamps[i] - 1e-9))))
        nav.propagate_run(imu_run, k0, k1, (P, V, Pd, Ppv, Cs))
        k = k1 - 1  # the measurements of sample k + 1, then its row again
        tk = t[k + 1]
        while j < len(td) and td[j] <= tk + 1e-9:
            if not in_out(td[j]):
                if nav.v0 is not None:  # the outage is over: its clone goes
                    nav.drop_clone()
                n_accel, amp0 = 0, None
                nav.update_beams(beam_v[j], dvl_valid[j] & np.isfinite(beam_v[j]), w[k + 1])
                if lock[j]:
                    history_v.append(v_body[j])
                    history_t.append(td[j])
                    bridge_v = None
                    if mode == "accel_update" and outage is None:  # normal operation: the DVL works
                        a_hat = _acceleration(estimator, label_truth, j, history_v, history_t, window)
                        if a_hat is not None:
                            accel_update(a_hat, history_t[-1], k, sig_a)
            elif mode != "ins_only":

                def context(t_from, k=k):
                    sel = slice(int(np.searchsorted(t, t_from)), k + 2)
                    last = None if dep is None or jd == 0 else float(dep["depth_m"][jd - 1])
                    return {
                        "imu": {"time_s": t[sel], "specific_force_mps2": f[sel], "angular_rate_radps": w[sel]},
                        "C_nb": nav.C.copy(),
                        "depth_m": last,
                        "gyro_bias_radps": nav.bg.copy(),
                        "accel_bias_mps2": nav.ba.copy(),
                    }

                a_hat = _acceleration(
                    estimator, label_truth, j, history_v, history_t, window, context if takes_context else None
                )
                if amp0 is None:  # the dynamics the DVL saw last, before any bridged velocity
                    pings = getattr(bridge_sigma, "regime_pings", None)
                    amp0 = regime_feature(history_v, history_t, window, pings)
                    # τ of the rollout tables counts from the last measured ping, not the outage start
                    t_meas = history_t[-1] if history_t else outage[0]
                if a_hat is not None:
                    dt_ping = td[j] - history_t[-1] if history_t else 1.0
                    if mode == "bridge":
                        if bridge_v is None:  # start from the filter's body velocity, not one noisy ping
                            bridge_v, n_bridge = nav.C.T @ nav.v, 0
                            if cfg.bridge_clone:  # ... as a change since now, against a clone of now
                                nav.clone_velocity()
                                bridge_v = np.zeros(3)
                            held_v = bridge_v
                        else:  # trapezoid over the ping interval
                            bridge_v = bridge_v + 0.5 * (a_prev + a_hat) * (td[j] - t_prev)
                        a_prev, t_prev = a_hat, td[j]
                        tau = td[j] - t_meas
                        sig = (
                            cfg.bridge_sigma0 + bridge_rate * tau
                            if bridge_sigma is None
                            else sigma_at(bridge_sigma, tau)
                        )
                        v_use, sig_held = bridge_v, np.inf if hold_sigma is None else sigma_at(hold_sigma, tau)
                        if sig_held < sig:
                            v_use, sig = held_v, sig_held
                            n_held += 1
                        n_bridge += 1
                        bridge_log.append((td[j], *v_use, sig))
                        sig = sig * np.sqrt(n_bridge) if cfg.bridge_correlated else sig
                        if cfg.bridge_clone:
                            nav.update_velocity_change(v_use, sig)
                        else:
                            nav.update_body_velocity(v_use, sig)
                    else:
                        n_accel += 1
                        accel_update(a_hat, td[j], k, outage_accel_sigma(td[j] - t_meas, n_accel))
                    # the estimator's next window continues with the propagated velocity
                    history_v.append(history_v[-1] + a_hat * dt_ping if history_v else nav.C.T @ nav.v)
                    history_t.append(td[j])
            j += 1
        if dep is not None:
            while jd < len(dep["time_s"]) and dep["time_s"][jd] <= tk + 1e-9:
                nav.update_depth(dep["depth_m"][jd])
                jd += 1
        while jh < len(t_head) and t_head[jh] <= tk + 1e-9:
            nav.update_heading(heading[1][jh], heading[2])
            jh += 1
        P[k + 1], V[k + 1], Pd[k + 1], Ppv[k + 1] = nav.p, nav.v, np.diag(nav.P)[:15], nav.P[:6, :6]
        if delayed:
            Cs[k + 1] = nav.C
    return {
        "time_s": t[:K],
        "pos_ned_m": P,
        "vel_ned_mps": V,
        "P_diag": Pd,
        "P_pos_vel": Ppv,
        "ba": nav.ba,
        "bg": nav.bg,
        "rejected": nav.rejected,
        "bridge_held": n_held,
        "accel_nis": np.array(accel_nis),
        "bridge_log": np.array(bridge_log, float).reshape(-1, 5),
    }


def _acceleration(estimator, label_truth, j, history_v, history_t, window, context=None):
    """vdot_b estimate at ping j from the last `window` (real or bridged) velocities, or the truth;
    `context` (a callable giving the context dict, None for estimators without one) is passed on."""
    if label_truth is not None:
        return label_truth[j]
    if len(history_v) < window:
        return None
    X = np.asarray(history_v[-window:])[None]
    T = np.asarray(history_t[-window:])[None]
    if context is not None:
        a, ok = estimator(X, T, np.ones((1, window), bool), context=context(T[0, 0]))
    else:
        a, ok = estimator(X, T, np.ones((1, window), bool))
    return np.asarray(a)[0] if bool(np.asarray(ok)[0]) else None
