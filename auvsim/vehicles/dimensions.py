"""A vehicle file from a torpedo AUV's dimensions, computed as Fossen's REMUS 100 model is.

The hull is the prolate spheroid of the vehicle's length L and diameter D (a = L/2, b = D/2) in
water of density rho (Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed.,
2021, §8.4; his remus100.py):

    mass           m = 4/3 pi rho a b^2 (neutral), or the mass given (then B = rho g V != W)
    inertia (CG)   Ix = 2/5 m b^2, Iy = Iz = 1/5 m (a^2 + b^2); CG z_g below the CB (default
                   0.02 m x D / 0.19 m, REMUS's 0.02 m scaled)
    added mass     diag(m k1, m k2, m k2, 0.3 Ix, k' Iy, k' Iy) with Lamb's k-factors of the spheroid
                   (e = sqrt(1 - (b/a)^2); alpha0, beta0 as in Fossen eq. 8.80); Munk moments zeroed
    hull           S = 0.7 L D, CD0 = 0.42 pi b^2 / S, Oswald 0.7, Hoerner cross-flow 1.1977 over
                   40 midpoint strips
    damping        REMUS's structure, time constants scaled by sqrt(L / 1.6 m) (Froude time)
    fins           REMUS's lift slopes (rudder 0.5, stern planes 0.7 per rad) at x = -L/2, area
                   REMUS's 0.0133 m^2 x L D / (1.6 m x 0.19 m) unless given; +-15 deg, T = 0.1 s
    propeller      REMUS's K_T, K_Q, J_max; diameter 0.14 m x D / 0.19 m, max rpm 1525 x 0.19 m / D
                   (the same tip speed) unless given
    autopilot      REMUS's gains, the speed loop's scaled by the rpm scale (tests/guidance tune
                   REMUS's; check a new vehicle's step responses before trusting them)

With REMUS's dimensions (1.6 m x 0.19 m) every field equals models_xml/remus100_fossen's but the
cross-flow quadrature (Fossen's 21-point rule there, the midpoint rule here) and the damping
time constants' scale (1 there). `trim_warnings` names a weight/buoyancy mismatch beyond
TRIM_RANGE and a CG above the CB. All lengths m, masses kg, FRD at CO = CB.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

#: |W - B| / W beyond which a vehicle is out of trim for a small pitch/plane trim to hold depth
TRIM_RANGE = 0.02
REMUS_L, REMUS_D = 1.6, 0.19


@dataclasses.dataclass(frozen=True)
class Dimensions:
    """What `auvsim vehicle new` takes; None: the default the module doc gives."""

    name: str
    length_m: float
    diameter_m: float
    mass_kg: float | None = None
    cg_below_cb_m: float | None = None
    fin_area_m2: float | None = None
    prop_diameter_m: float | None = None
    max_rpm: float | None = None
    rho: float = 1026.0
    gravity: float = 9.81

    def check(self) -> None:
        if not (self.name and all(c.isalnum() or c in "_-" for c in self.name)):
            raise ValueError(f"vehicle name {self.name!r}: letters, digits, _ and - only")
        for field in ("length_m", "diameter_m", "mass_kg", "fin_area_m2", "prop_diameter_m", "max_rpm", "rho"):
            v = getattr(self, field)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"--{field.replace('_', '-')}: must be a positive number, got {v!r}")
        if self.cg_below_cb_m is not None and not math.isfinite(self.cg_below_cb_m):
            raise ValueError(f"--cg-below-cb-m: not finite ({self.cg_below_cb_m})")
        if not self.length_m > self.diameter_m:
            raise ValueError(f"--length-m {self.length_m} must exceed --diameter-m {self.diameter_m} (a torpedo hull)")


def lamb_k_factors(length_m: float, diameter_m: float) -> tuple[float, float, float]:
    """Lamb's k-factors (k1 surge, k2 sway/heave, k' pitch/yaw) of a prolate spheroid."""
    a, b = length_m / 2, diameter_m / 2
    e = math.sqrt(1 - (b / a) ** 2)
    lg = math.log((1 + e) / (1 - e))
    alpha0 = 2 * (1 - e * e) / e**3 * (0.5 * lg - e)
    beta0 = 1 / e**2 - (1 - e * e) / (2 * e**3) * lg
    k1, k2 = alpha0 / (2 - alpha0), beta0 / (2 - beta0)
    kp = e**4 * (beta0 - alpha0) / ((2 - e * e) * (2 * e * e - (2 - e * e) * (beta0 - alpha0)))
    return k1, k2, kp


def parameters(d: Dimensions) -> dict:
    """The vehicle's fields: {"hydro": {hydro_* name: value}, "autopilot": {...}, "body": {...}}."""
    d.check()
    L, D = float(d.length_m), float(d.diameter_m)
    a, b = L / 2, D / 2
    volume = 4 / 3 * math.pi * a * b * b
    m_neutral = d.rho * volume
    m = m_neutral if d.mass_kg is None else float(d.mass_kg)
    Ix, Iy = 2 / 5 * m * b * b, 1 / 5 * m * (a * a + b * b)
    k1, k2, kp = lamb_k_factors(L, D)
    # the added mass is the displaced water's (Fossen: of the neutral spheroid), whatever the vehicle weighs
    Ixw, Iyw = 2 / 5 * m_neutral * b * b, 1 / 5 * m_neutral * (a * a + b * b)
    M_A = np.diag([m_neutral * k1, m_neutral * k2, m_neutral * k2, 0.3 * Ixw, kp * Iyw, kp * Iyw])
    S = 0.7 * L * D
    fin = 0.0133 * (L * D) / (REMUS_L * REMUS_D) if d.fin_area_m2 is None else float(d.fin_area_m2)
    prop_d = 0.14 * D / REMUS_D if d.prop_diameter_m is None else float(d.prop_diameter_m)
    rpm = 1525.0 * REMUS_D / D if d.max_rpm is None else float(d.max_rpm)
    zg = 0.02 * D / REMUS_D if d.cg_below_cb_m is None else float(d.cg_below_cb_m)
    t = math.sqrt(L / REMUS_L)
    rpm_scale = rpm / 1525.0
    hydro = {
        "hydro_rho": d.rho,
        "hydro_gravity": d.gravity,
        "hydro_buoyancy": m_neutral * d.gravity,
        "hydro_r_cb": [0.0, 0.0, 0.0],
        "hydro_added_mass": M_A.ravel().tolist(),
        "hydro_munk_moments": 0,
        "hydro_lin_damp_time_constants": [20 * t, 20 * t, 20 * t, 1 * t],
        "hydro_lin_damp_zeta": [0.3, 0.8],
        "hydro_lin_damp_speed_decay": 3,
        "hydro_quad_damping": [0.0] * 6,
        "hydro_hull_length": L,
        "hydro_hull_diameter": D,
        "hydro_hull_ref_area": S,
        "hydro_hull_cd0": 0.42 * math.pi * b * b / S,
        "hydro_hull_oswald": 0.7,
        "hydro_crossflow_cd": 1.1977,
        "hydro_crossflow_strips": 40,
        "hydro_rudder": [fin, 0.5, -a],
        "hydro_stern_planes": [fin, 0.7, -a],
        "hydro_fin_max_deg": 15,
        "hydro_fin_time_constant": 0.1,
        "hydro_prop_diameter": prop_d,
        "hydro_prop_thrust_deduction": 0.1,
        "hydro_prop_wake_factor": 0.944,
        "hydro_prop_kt": [0.4566, 0.1798],
        "hydro_prop_kq": [0.0700, 0.0312],
        "hydro_prop_jmax": 0.6632,
        "hydro_prop_max_rpm": rpm,
        "hydro_prop_time_constant": 1.0,
        "hydro_prop_roll_torque_fraction": 0.1,
    }
    autopilot = {
        "speed_kp": 400.0 * rpm_scale,
        "speed_ki": 40.0 * rpm_scale,
        "heading_kp": 1.2,
        "heading_ki": 0.02,
        "heading_kd": 1.2,
        "depth_kp": 0.08,
        "depth_ki": 0.001,
        "pitch_max_deg": 25.0,
        "pitch_kp": 1.5,
        "pitch_kd": 1.0,
    }
    body = {"mass": m, "cg_flu": [0.0, 0.0, -zg], "inertia": [Ix, Iy, Iy], "semi_axes": [a, b, b]}
    return {"hydro": hydro, "autopilot": autopilot, "body": body}


def _numbers(v) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(v))


def vehicle_xml(d: Dimensions) -> str:
    """The MJCF vehicle file (models_xml layout: hydro_* and autopilot_* custom fields, one body)."""
    p = parameters(d)
    b = p["body"]
    lines = [
        "<!--",
        f"  {d.name}: made by `auvsim vehicle new` from its dimensions (auvsim/vehicles/dimensions.py:",
        f"  Fossen's spheroid model, as REMUS 100's). L = {d.length_m} m, D = {d.diameter_m} m. MJCF body",
        "  in MuJoCo's FLU frame, origin at the centre of buoyancy; hydro_* fields FRD at CO, SI. See README.md.",
        "-->",
        f'<mujoco model="{d.name}">',
        "  <custom>",
        f'    <text name="description" data="{d.name}: {d.length_m} m x {d.diameter_m} m spheroid hull (auvsim vehicle new)"/>',
    ]
    for k, v in p["hydro"].items():
        lines.append(f'    <numeric name="{k}" data="{_numbers(v)}"/>')
    for k, v in p["autopilot"].items():
        lines.append(f'    <numeric name="autopilot_{k}" data="{_numbers(v)}"/>')
    lines += [
        "  </custom>",
        "  <worldbody>",
        '    <body name="vehicle">',
        f'      <inertial pos="{_numbers(b["cg_flu"])}" mass="{float(b["mass"])!r}" diaginertia="{_numbers(b["inertia"])}"/>',
        f'      <geom name="hull" type="ellipsoid" size="{_numbers(b["semi_axes"])}" contype="0" conaffinity="0" '
        'rgba="0.9 0.7 0.1 1"/>',
        "    </body>",
        "  </worldbody>",
        "</mujoco>",
        "",
    ]
    return "\n".join(lines)


def readme(d: Dimensions, summary: dict) -> str:
    """The folder's README: the inputs, what was computed and how (this module's doc), the checks."""
    p = parameters(d)
    inputs = {k: v for k, v in dataclasses.asdict(d).items() if v is not None}
    rows = "\n".join(f"| `{k}` | {v} |" for k, v in inputs.items())
    doc = __doc__.split("\n\n", 1)[1].split("\n\nWith REMUS")[0]
    warn = "\n".join(f"- {w}" for w in summary.get("warnings", [])) or "- none"
    return f"""# {d.name}

Made by `auvsim vehicle new` (auvsim/vehicles/dimensions.py) from the dimensions below: Fossen's
prolate-spheroid model of a torpedo AUV, as his REMUS 100 (Fossen, *Handbook of Marine Craft
Hydrodynamics and Motion Control*, 2nd ed., 2021, §8.4). The file is `{d.name}.xml`; use the
folder or the file wherever auvsim takes a vehicle (`--vehicle {d.name}/`).

| input | value |
| --- | --- |
{rows}

## How each field was computed

```
{doc}
```

## Checks when it was made

mass {p["body"]["mass"]:.3f} kg, buoyancy {p["hydro"]["hydro_buoyancy"]:.1f} N, top speed
{summary.get("top_speed_mps", float("nan")):.2f} m/s at {p["hydro"]["hydro_prop_max_rpm"]:.0f} rpm (thrust = drag, level).
Warnings:

{warn}

Before trusting it: `auvsim validate {d.name}/` (turning circle, step responses), and compare its
kinematics with your vehicle's logs (`python -m auvsim.calibration.kinematics check`).
"""


def trim_warnings(mass_kg: float, buoyancy_n: float, gravity: float, cg_z_frd_m: float, cb_z_frd_m: float) -> list:
    """Warnings for a weight/buoyancy mismatch beyond TRIM_RANGE and a CG not below the CB (FRD z down)."""
    out = []
    W = mass_kg * gravity
    if abs(W - buoyancy_n) > TRIM_RANGE * W:
        out.append(
            f"weight {W:.1f} N and buoyancy {buoyancy_n:.1f} N differ by {100 * (buoyancy_n - W) / W:+.1f} %, "
            f"beyond the {100 * TRIM_RANGE:.0f} % a small pitch/plane trim holds"
        )
    if cg_z_frd_m <= cb_z_frd_m:
        out.append(
            f"the CG (z = {cg_z_frd_m:g} m FRD) is not below the CB (z = {cb_z_frd_m:g} m): no roll/pitch restoring"
        )
    return out
