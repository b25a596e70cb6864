"""Scripted mutations of the hydrodynamics, sensors, labels, navigation and the linear filter: does the test suite
catch wrong physics?

    python tests/mutations.py [--only NAME ...] [--out docs/mutations.md]

Each mutation edits the numpy model (auvsim/dynamics/hydrodynamics.py) and the compiled
kernel (auvsim/dynamics/kernel.py, auvsim/environment/waves.py) alike, or a sensor or label
(auvsim/sensors/), the navigation filter (auvsim/navigation/) or the linear prediction filter
(auvsim/estimation/linear_filter.py), in a copy of the
repository in a temporary folder, and runs the physics tests there; the
working tree is never touched. A mutation is *caught* when a test fails, and
the first failing test is reported. An unmutated run must pass first.
Writes a markdown table (default docs/mutations.md). Takes a few minutes
(every mutation recompiles the kernel); not part of the test suite.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HYD, KER, WAV = "auvsim/dynamics/hydrodynamics.py", "auvsim/dynamics/kernel.py", "auvsim/environment/waves.py"
IMU, DVL = "auvsim/sensors/imu.py", "auvsim/sensors/dvl.py"
INS, NAV = "auvsim/navigation/strapdown.py", "auvsim/navigation/filter.py"
EKF = "auvsim/navigation/ekf_update.py"
LIN = "auvsim/estimation/linear_filter.py"
CUR = "auvsim/estimation/current_model.py"
TESTS = [  # closed forms first, so that the first failing test names the closed form a mutation breaks
    "tests/dynamics/test_hydro_physics.py",
    "tests/sensors/test_closed_form_labels.py",
    "tests/dynamics/test_hydrodynamics.py",
    "tests/dynamics/test_dynamics.py",
    "tests/dynamics/test_validation.py",
    "tests/environment/test_waves.py",
    "tests/dynamics/test_fin_rate_limit.py",
    "tests/sensors/test_imu_depth.py",
    "tests/sensors/test_dvl.py",
    "tests/navigation/test_navigation.py",
    "tests/navigation/test_clone.py",
    "tests/navigation/test_rollout.py",
    "tests/navigation/test_ekf_update.py",
    "tests/navigation/test_timing.py",
    "tests/estimation/test_linear_filter.py",
    "tests/estimation/test_current_model.py",
]

# name: [(file, old text, new text), ...]; each old text must occur exactly once
MUTATIONS: dict[str, list[tuple[str, str, str]]] = {
    "cross-flow strips at left ends (the old rule)": [
        (HYD, "dx * (np.arange(strips) + 0.5)", "dx * np.arange(strips)")
    ],
    "cross-flow coefficient doubled": [(HYD, 'h["hydro_crossflow_cd"] * dx', 'h["hydro_crossflow_cd"] * dx * 2')],
    "rudder lift with u instead of the relative speed": [
        (HYD, "Y_r = -self.k_rudder * Urh2 * d_r", "Y_r = -self.k_rudder * u * u * d_r"),
        (KER, "Y_r = -P[P_KR] * (ur * ur + vr * vr) * d_r", "Y_r = -P[P_KR] * (ur * ur) * d_r"),
    ],
    "sign: propeller thrust": [
        (HYD, "(1 - self.t_prop) * X_p", "-(1 - self.t_prop) * X_p"),
        (KER, "(1 - P[P_TPROP]) * X_p", "-(1 - P[P_TPROP]) * X_p"),
    ],
    "sign: propeller roll torque": [
        (HYD, "tau[:, 3] = self.roll_frac * Q_p", "tau[:, 3] = -self.roll_frac * Q_p"),
        (KER, "rhs[3] += P[P_ROLL] * Q_p", "rhs[3] -= P[P_ROLL] * Q_p"),
    ],
    "sign: fin induced drag": [
        (HYD, "X_fins = Y_r * d_r + Z_s * d_s", "X_fins = -(Y_r * d_r + Z_s * d_s)"),
        (KER, "+ Y_r * d_r\n            + Z_s * d_s\n", "- Y_r * d_r\n            - Z_s * d_s\n"),
    ],
    "sign: rudder sway force": [
        (HYD, "tau[:, 1] = Y_r -", "tau[:, 1] = -Y_r -"),
        (KER, "rhs[1] += Y_r -", "rhs[1] += -Y_r -"),
    ],
    "sign: rudder yaw moment": [
        (HYD, "self.x_r * Y_r -", "-self.x_r * Y_r -"),
        (KER, "P[P_XR] * Y_r - cf", "-P[P_XR] * Y_r - cf"),
    ],
    "sign: stern-plane heave force": [
        (HYD, "tau[:, 2] = Z_s -", "tau[:, 2] = -Z_s -"),
        (KER, "rhs[2] += Z_s -", "rhs[2] += -Z_s -"),
    ],
    "sign: stern-plane pitch moment": [
        (HYD, "-self.x_s * Z_s", "self.x_s * Z_s"),
        (KER, "-P[P_XS] * Z_s", "P[P_XS] * Z_s"),
    ],
    "sign: hull drag": [
        (HYD, "+ X_fins - ca * F_drag", "+ X_fins + ca * F_drag"),
        (KER, "- ca * qS * CD", "+ ca * qS * CD"),
    ],
    "sign: hull lift": [(HYD, "- ca * F_lift", "+ ca * F_lift"), (KER, "- ca * qS * CL", "+ ca * qS * CL")],
    "sign: cross-flow sway force": [
        (HYD, "- sb * F_side_drag - self.cf_gain * Uh.sum(1)", "- sb * F_side_drag + self.cf_gain * Uh.sum(1)"),
        (KER, "- sb * F_side_drag - cf * Yc", "- sb * F_side_drag + cf * Yc"),
    ],
    "sign: cross-flow heave force": [
        (HYD, "- self.cf_gain * Uv.sum(1)", "+ self.cf_gain * Uv.sum(1)"),
        (KER, "- cf * Zc", "+ cf * Zc"),
    ],
    "sign: cross-flow pitch moment": [
        (HYD, "+ self.cf_gain * (Uv @ self.strip_x)", "- self.cf_gain * (Uv @ self.strip_x)"),
        (KER, "Z_s + cf * Mc", "Z_s - cf * Mc"),
    ],
    "sign: cross-flow yaw moment": [
        (HYD, "- self.cf_gain * (Uh @ self.strip_x)", "+ self.cf_gain * (Uh @ self.strip_x)"),
        (KER, "Y_r - cf * Nc", "Y_r + cf * Nc"),
    ],
    "sign: linear damping": [
        (HYD, "return d * nu_r + self.d_quad", "return -d * nu_r + self.d_quad"),
        (KER, "- dl * nur[a] -", "+ dl * nur[a] -"),
    ],
    "sign: quadratic damping": [
        (HYD, "+ self.d_quad * np.abs(nu_r) * nu_r", "- self.d_quad * np.abs(nu_r) * nu_r"),
        (KER, "- d_quad[a] * abs(nur[a]) * nur[a]", "+ d_quad[a] * abs(nur[a]) * nur[a]"),
    ],
    "sign: hull side lift": [
        (HYD, "tau[:, 1] = Y_r - cb * F_side", "tau[:, 1] = Y_r + cb * F_side"),
        (KER, "rhs[1] += Y_r - cb * F_side", "rhs[1] += Y_r + cb * F_side"),
    ],
    "hull side-lift induced drag dropped": [
        (HYD, "+ sb * F_side - cb * F_side_drag", "+ sb * F_side"),
        (KER, "+ sb * F_side\n            - cb * F_side_drag\n", "+ sb * F_side\n"),
    ],
    "sign: fin drag": [
        (HYD, "X_fins = X_fins - self.k_rudder_drag", "X_fins = X_fins + self.k_rudder_drag"),
        (KER, "- P[P_KRD] * (ur * ur + vr * vr)", "+ P[P_KRD] * (ur * ur + vr * vr)"),
    ],
    "fin drag on the rudder's speed without sway": [
        (HYD, "self.k_rudder_drag * Urh2 * d_r", "self.k_rudder_drag * u * u * d_r"),
        (KER, "P[P_KRD] * (ur * ur + vr * vr)", "P[P_KRD] * (ur * ur)"),
    ],
    "fin rate limit ignored by the world": [
        (KER, "            ctrl[3 * i + j] += d", "            ctrl[3 * i + j] = target[i, j]"),
    ],
    "sign: restoring force": [
        (HYD, "g[:, :3] = -(f_g + f_b)", "g[:, :3] = (f_g + f_b)"),
        (KER, "rhs[0] += fgx + fbx", "rhs[0] -= fgx + fbx"),
        (KER, "rhs[1] += fgy + fby", "rhs[1] -= fgy + fby"),
        (KER, "rhs[2] += fgz + fbz", "rhs[2] -= fgz + fbz"),
    ],
    "sign: restoring moment": [
        (HYD, "g[:, 3:] = -(cross(", "g[:, 3:] = (cross("),
        (KER, "rhs[3] += gy * fgz", "rhs[3] -= gy * fgz"),
        (KER, "rhs[4] += gz * fgx", "rhs[4] -= gz * fgx"),
        (KER, "rhs[5] += gx * fgy", "rhs[5] -= gx * fgy"),
    ],
    "sign: rigid-body Coriolis": [
        (
            HYD,
            "self.external_forces(nu_r, act)\n            - c_rb\n",
            "self.external_forces(nu_r, act)\n            + c_rb\n",
        ),
        (KER, "rhs[a] = -pv[PV_CRB + a, i] - pv[PV_CA + a, i]", "rhs[a] = pv[PV_CRB + a, i] - pv[PV_CA + a, i]"),
    ],
    "sign: added-mass Coriolis": [
        (HYD, "- self.coriolis(self.M_a_T, self._E_a_flat, nu_r)", "+ self.coriolis(self.M_a_T, self._E_a_flat, nu_r)"),
        (KER, "rhs[a] = -pv[PV_CRB + a, i] - pv[PV_CA + a, i]", "rhs[a] = -pv[PV_CRB + a, i] + pv[PV_CA + a, i]"),
    ],
    "sign: added mass of the rotating current (M_A nu_c_dot)": [
        (HYD, "rhs += nu_c_dot @ self.M_a_T", "rhs -= nu_c_dot @ self.M_a_T"),
        (KER, "rhs[a] += M_a[a, 0] * ncx", "rhs[a] -= M_a[a, 0] * ncx"),
    ],
    "sign: wave Froude-Krylov force": [
        (WAV, "f_fk = displaced_mass_kg * a_b", "f_fk = -displaced_mass_kg * a_b"),
        (WAV, "f[a] = m_disp * ab[a]", "f[a] = -m_disp * ab[a]"),
    ],
    "added-mass Coriolis on the ground velocity instead of the water-relative one": [
        (HYD, "- self.coriolis(self.M_a_T, self._E_a_flat, nu_r)", "- self.coriolis(self.M_a_T, self._E_a_flat, nu)"),
        (KER, "_matvec(M_a, pv, PV_NUR, PV_SA, n, False)", "_matvec(M_a, pv, PV_NU, PV_SA, n, False)"),
        (
            KER,
            'vehicles in the inner loop from VECTOR_MIN on."""\n',
            'vehicles in the inner loop from VECTOR_MIN on."""\n    PV_NUR = PV_NU\n',
        ),
    ],
    "wave fluid acceleration not rotated into the body frame": [
        (WAV, 'a_b = np.einsum("nji,nj->ni", C_nb, a_fluid_ned)', "a_b = np.array(a_fluid_ned, float)"),
        (
            WAV,
            "bx = R[0, 0] * ax - R[1, 0] * ay - R[2, 0] * az\n"
            "        by = -(R[0, 1] * ax - R[1, 1] * ay - R[2, 1] * az)\n"
            "        bz = -(R[0, 2] * ax - R[1, 2] * ay - R[2, 2] * az)\n",
            "bx, by, bz = ax, ay, az\n",
        ),
    ],
    "depth sensor ignores its lever arm": [
        (
            IMU,
            "z_true = self._pos[:k, :, 2] + (self._down[:k] * self.r).sum(axis=2)",
            "z_true = self._pos[:k, :, 2] + 0.0",
        ),
    ],
    "DVL inertial-acceleration label without ω × v": [
        (DVL, "nu_dot[rs, vs, :3] + frames.cross(w[rs, vs], v[rs, vs])", "nu_dot[rs, vs, :3].copy()"),
    ],
    "wave phases turned the wrong way between exact evaluations": [
        (WAV, "c[j] = c0 * cd - s0 * sd", "c[j] = c0 * cd + s0 * sd"),
    ],
    "wave phase polynomial without its d^7 term": [
        (WAV, "(_S7 + d2 * _S9)", "(0.0 + d2 * _S9)"),
    ],
    "sign: wave added-mass force": [
        (WAV, "out = a_b @ np.asarray(M_a)[:, :3].T", "out = -(a_b @ np.asarray(M_a)[:, :3].T)"),
        (WAV, "acc += M_a[a, b] * ab[b]", "acc -= M_a[a, b] * ab[b]"),
    ],
    "INS: gravity left out of the increments' velocity": [
        (INS, "v1 = v + C0 @ (dv[k + 1] - ba * h) + g * h", "v1 = v + C0 @ (dv[k + 1] - ba * h)"),
    ],
    "INS covariance: sign of the tilt-to-velocity coupling": [
        (INS, "F[3 + a, 6 + b] = -S[a, b]", "F[3 + a, 6 + b] = S[a, b]")
    ],
    "heading update without the tilt terms of its Jacobian": [
        (NAV, "np.array([-C[2, 0] * C[0, 0] / d, -C[2, 0] * C[1, 0] / d, 1.0])", "np.array([0.0, 0.0, 1.0])"),
    ],
    "depth update: sign of its attitude Jacobian": [
        (NAV, "return float(r[2]), np.array([r[1], -r[0], 0.0])", "return float(r[2]), np.array([-r[1], r[0], 0.0])")
    ],
    "EKF update without the Joseph form's K R Kᵀ": [
        (EKF, "P[:, :] = IKH @ P @ IKH.T + K @ R @ K.T", "P[:, :] = IKH @ P @ IKH.T")
    ],
    "bridged velocities counted as independent": [
        (NAV, "bridge_correlated: bool = True", "bridge_correlated: bool = False")
    ],
    "bridge clone: its cross-covariance not propagated": [
        (INS, "        P[:15, 15:] = X\n", "        P[:15, 15:] = P[:15, 15:]\n"),
        (INS, "        P[15:, :15] = X.T\n", "        P[15:, :15] = P[15:, :15]\n"),
    ],
    "bridge clone: sign of the cloned velocity's Jacobian": [(NAV, "H[:, 15:18] = -C0t", "H[:, 15:18] = C0t")],
    "bridge σ read at the time since the outage start, not the last measured ping": [
        (NAV, "tau = td[j] - t_meas", "tau = td[j] - outage[0]")
    ],
    "current model: the current turned against the heading's change": [
        (CUR, "c[0] * np.cos(dpsi) + c[1] * np.sin(dpsi)", "c[0] * np.cos(dpsi) - c[1] * np.sin(dpsi)")
    ],
    "current model: the heading integrated from the body yaw rate, not the rate about NED down": [
        (CUR, "rate = np.asarray(w_imu, float) @ np.asarray(C_now, float)[2]", "rate = np.asarray(w_imu, float)[:, 2]")
    ],
    "current model: the filter's gyro bias estimate left in the rates": [
        (CUR, '- np.asarray(context.get("gyro_bias_radps", np.zeros(3)))', "+ 0.0")
    ],
    "accel update in an outage with its normal-operation σ": [
        (NAV, "return max(s_roll, sig_a) * (np.sqrt(n) if cfg.bridge_correlated else 1.0)", "return sig_a")
    ],
    "accel update: a delayed estimate applied at the ping": [
        (NAV, "kq = sample_at(t_newest - accel_lag_s, k_now) if delayed else k_now + 1", "kq = k_now + 1")
    ],
    "accel update: a delayed estimate predicted from the present attitude and velocity": [
        (NAV, "past = (Cs[kq], V[kq]) if kq < k_now + 1 else (None, None)", "past = (None, None)")
    ],
    "lag calibration: the first lag, not the best": [
        ("auvsim/navigation/timing.py", "i = int(np.argmin(rmse))", "i = 0")
    ],
    "linear filter: lags oldest first": [
        (
            LIN,
            "return np.where(ok[:, None, None], d, 0.0)[:, ::-1], ok",
            "return np.where(ok[:, None, None], d, 0.0), ok",
        )
    ],
    "linear filter: ridge pulls to zero, not to the prior": [
        (LIN, "w0 = None if prior is None else np.r_[0.0, prior[k]]", "w0 = None")
    ],
}


def copy_repo(dst: Path) -> None:
    for name in ("auvsim", "models_xml", "tests", "pyproject.toml"):
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dst / name, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
        else:
            shutil.copy2(src, dst / name)


def misplaced(root: Path = ROOT, names=None) -> list[str]:
    """The mutations whose old texts do not occur exactly once in the sources under `root` (the code
    moved on): checked before anything runs, and by tests/test_mutation_texts.py in the suite."""
    bad = []
    for name in names or MUTATIONS:
        for file, old, _ in MUTATIONS[name]:
            n = (root / file).read_text().count(old)
            if n != 1:
                bad.append(f"{name}: {old!r} occurs {n} times in {file}, not once")
    return bad


def apply(dst: Path, edits) -> None:
    for file, old, new in edits:
        p = dst / file
        p.write_text(p.read_text().replace(old, new))


def run_tests(dst: Path) -> tuple[bool, str, float]:
    t0 = time.time()
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *TESTS],
        cwd=dst,
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(dst), "PATH": "/usr/bin:/bin", "NUMBA_CACHE_DIR": str(dst / ".numba")},
    )
    failed = [ln.split(" ")[1] for ln in proc.stdout.splitlines() if ln.startswith(("FAILED ", "ERROR "))]
    return proc.returncode == 0, (failed[0] if failed else proc.stdout.strip().splitlines()[-1]), time.time() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None, help="run only these mutation names")
    ap.add_argument("--out", default=str(ROOT / "docs" / "mutations.md"))
    args = ap.parse_args(argv)
    names = args.only or list(MUTATIONS)
    bad = misplaced(ROOT, names)
    if bad:
        raise SystemExit("mutation texts to update:\n" + "\n".join(bad))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        copy_repo(base)
        ok, first, secs = run_tests(base)
        print(f"unmutated: {'pass' if ok else 'FAIL ' + first} ({secs:.0f} s)", flush=True)
        if not ok:
            return 1
        for name in names:
            d = Path(tmp) / f"m{len(rows)}"
            copy_repo(d)
            apply(d, MUTATIONS[name])
            passed, first, secs = run_tests(d)
            rows.append((name, not passed, first))
            print(f"{'caught' if not passed else 'MISSED'}: {name} — {first} ({secs:.0f} s)", flush=True)
            shutil.rmtree(d)
    caught = sum(c for _, c, _ in rows)
    lines = [
        "# Mutation check of the hydrodynamics, sensors, labels and navigation",
        "",
        "Made by `python tests/mutations.py` (each mutation applied to the numpy model and the compiled",
        "kernel alike, or to a sensor, a label or the navigation filter, in a copy of the repository; the",
        "physics, sensor and navigation tests run on each:",
        f"`{' '.join(TESTS)}`).",
        "",
        f"**{caught} of {len(rows)} mutations caught.**",
        "",
        "| mutation | caught | first failing test |",
        "| --- | --- | --- |",
    ]
    lines += [f"| {n} | {'yes' if c else '**no**'} | `{f}` |" for n, c, f in rows]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"{caught}/{len(rows)} caught; wrote {args.out}")
    return 0 if caught == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
