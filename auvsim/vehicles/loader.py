"""Vehicle description: one MJCF file per vehicle (models_xml/<name>/<name>.xml), loaded and validated.

The MJCF body carries geometry and the rigid-body mass and inertia (MuJoCo's
FLU body frame, origin at the centre of origin CO). The hydrodynamic
parameters sit beside it in `<custom><numeric name="hydro_..."/>` fields, all
in SI units and in Fossen's FRD body frame at CO. `load_vehicle` reads both,
checks every field and builds the 6x6 mass matrices.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from auvsim import frames


def _models_dir() -> Path:
    """The shipped vehicles: package data `auvsim.models_xml` in an installed wheel (mapped from the
    top-level models_xml/ by pyproject.toml), else models_xml/ beside the package in a checkout."""
    from importlib import resources

    inside = Path(str(resources.files("auvsim") / "models_xml"))
    beside = Path(__file__).resolve().parents[2] / "models_xml"
    return inside if inside.is_dir() else beside


#: folder of the shipped vehicles, one folder each: models_xml/<name>/<name>.xml + README.md
MODELS_DIR = _models_dir()


class VehicleConfigError(ValueError):
    """A vehicle file is missing a field or holds an impossible value."""


# name: (number of values, check, description). Checks: "pos" > 0, "nonneg" >= 0,
# "any" finite, "bool" 0/1, "unit" in (0, 1].
FIELDS = {
    "hydro_rho": (1, "pos", "water density [kg/m^3]"),
    "hydro_gravity": (1, "pos", "gravitational acceleration [m/s^2]"),
    "hydro_buoyancy": (1, "pos", "buoyancy force B [N]"),
    "hydro_r_cb": (3, "any", "centre of buoyancy w.r.t. CO, FRD [m]"),
    "hydro_added_mass": (36, "any", "added-mass matrix M_A, FRD at CO, row-major [kg, kg m, kg m^2]"),
    "hydro_munk_moments": (1, "bool", "1 keeps the Munk-moment entries of C_A, 0 zeroes them"),
    "hydro_lin_damp_time_constants": (4, "pos", "T_surge, T_sway, T_heave, T_yaw [s]"),
    "hydro_lin_damp_zeta": (2, "nonneg", "relative damping in roll and pitch [-]"),
    "hydro_lin_damp_speed_decay": (1, "nonneg", "surge/sway linear damping scaled by exp(-k U_r), k [s/m]"),
    "hydro_quad_damping": (6, "nonneg", "quadratic damping d_i in -d_i |nu_i| nu_i [SI]"),
    "hydro_hull_length": (1, "pos", "hull length L [m]"),
    "hydro_hull_diameter": (1, "pos", "hull diameter [m]"),
    "hydro_hull_ref_area": (1, "pos", "lift/drag reference area S [m^2]"),
    "hydro_hull_cd0": (1, "nonneg", "parasitic drag coefficient on S [-]"),
    "hydro_hull_oswald": (1, "unit", "Oswald efficiency of the hull as a wing [-]"),
    "hydro_crossflow_cd": (1, "nonneg", "2-D cross-flow drag coefficient (Hoerner) [-]"),
    "hydro_crossflow_strips": (1, "strips", "number of strips n over the hull length, dx = L/n [-]"),
    "hydro_rudder": (3, "any", "rudder area [m^2], lift slope [1/rad], x position FRD [m]"),
    "hydro_stern_planes": (3, "any", "stern-plane area [m^2], lift slope [1/rad], x position FRD [m]"),
    "hydro_fin_max_deg": (1, "pos", "fin deflection limit [deg]"),
    "hydro_fin_time_constant": (1, "pos", "first-order fin actuator time constant [s]"),
    "hydro_prop_diameter": (1, "pos", "propeller diameter [m]"),
    "hydro_prop_thrust_deduction": (1, "nonneg", "thrust deduction t [-]"),
    "hydro_prop_wake_factor": (1, "pos", "advance speed Va = factor * U_r [-]"),
    "hydro_prop_kt": (2, "any", "K_T at J = 0 and J = J_max [-]"),
    "hydro_prop_kq": (2, "any", "K_Q at J = 0 and J = J_max [-]"),
    "hydro_prop_jmax": (1, "pos", "advance ratio J_max of the linear K_T/K_Q fit [-]"),
    "hydro_prop_max_rpm": (1, "pos", "propeller speed limit [rpm]"),
    "hydro_prop_time_constant": (1, "pos", "first-order propeller time constant [s]"),
    "hydro_prop_roll_torque_fraction": (1, "nonneg", "fraction of propeller torque applied in roll [-]"),
}


# Optional numeric fields: name: (default, (lowest, highest), description). A value outside
# the range is refused naming the field; the defaults reproduce Fossen's REMUS model.
OPTIONAL_FIELDS = {
    "hydro_hull_sway_lift": (
        0.0,
        (0.0, 2.0),
        "hull lift in the horizontal plane (sideslip) as a fraction of the vertical-plane "
        "lift slope [-]; 0 = Fossen's model (lift from angle of attack only), 1 = an "
        "axisymmetric hull",
    ),
    "hydro_fin_rate_max_degps": (
        0.0,
        (0.0, 1000.0),
        "fin servo slew-rate limit [deg/s] on the command entering the fin's "
        "first-order lag; 0 = no limit (Fossen's model)",
    ),
    "hydro_fin_drag_cd": (
        0.0,
        (0.0, 5.0),
        "fin drag coefficient per rad^2 of deflection on each fin's area, X = -1/2 rho U^2 A cd delta^2, "
        "beside the projection of the fin lift (profile and separation drag of a deflected fin) [1/rad^2]; "
        "0 = Fossen's model",
    ),
}


#: optional autopilot gains `<custom><numeric name="autopilot_<gain>" data="..."/>` (all or none;
#: SI units, see autopilot.AutopilotGains); each must be finite and >= 0 (pitch_max_deg > 0)
AUTOPILOT_FIELDS = (
    "speed_kp",
    "speed_ki",
    "heading_kp",
    "heading_ki",
    "heading_kd",
    "depth_kp",
    "depth_ki",
    "pitch_max_deg",
    "pitch_kp",
    "pitch_kd",
)

# Text fields `<custom><text name="hydro_..." data="..."/>`: name: (allowed values, default, description).
TEXT_FIELDS = {
    "hydro_crossflow_quadrature": (
        ("midpoint", "fossen"),
        "midpoint",
        "cross-flow strip rule: 'midpoint' (n strip centres, the integral's midpoint rule) or "
        "'fossen' (n + 1 full-weight points from -L/2 to +L/2, as Fossen's crossFlowDrag)",
    ),
}


@dataclasses.dataclass(frozen=True)
class Vehicle:
    """A validated vehicle: rigid body, hydrodynamics and actuator limits (SI, FRD at CO)."""

    name: str
    path: Path
    body_xml: str  # the MJCF <body> element, FLU frame, without a joint
    mass_kg: float
    r_cg_frd_m: np.ndarray  # centre of gravity w.r.t. CO, FRD [m]
    inertia_cg_frd: np.ndarray  # 3x3 inertia about CG, FRD axes [kg m^2]
    M_rb: np.ndarray  # 6x6 rigid-body mass matrix at CO, FRD
    M_a: np.ndarray  # 6x6 added-mass matrix at CO, FRD
    hydro: dict  # the hydro_* fields (floats or arrays), SI
    description: str = ""
    autopilot: dict = dataclasses.field(default_factory=dict)  # autopilot_* gains from the file (or empty)

    @property
    def M(self) -> np.ndarray:
        """Total 6x6 mass matrix M_RB + M_A at CO, FRD."""
        return self.M_rb + self.M_a

    @property
    def weight_n(self) -> float:
        return self.mass_kg * self.hydro["hydro_gravity"]

    @property
    def fin_max_rad(self) -> float:
        return np.deg2rad(self.hydro["hydro_fin_max_deg"])

    @property
    def max_rpm(self) -> float:
        return self.hydro["hydro_prop_max_rpm"]


def rigid_body_mass_matrix(m: float, r_g: np.ndarray, I_g: np.ndarray) -> np.ndarray:
    """M_RB at CO from mass m [kg], CG offset r_g [m] and inertia about CG I_g [kg m^2] (Fossen 3.44)."""
    S = frames.skew(r_g)
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * S
    M[3:, :3] = m * S
    M[3:, 3:] = I_g - m * S @ S
    return M


def resolve_vehicle_path(name_or_path: str | Path) -> Path:
    """A vehicle name from models_xml/ (e.g. 'remus100_fossen'), a path to an MJCF file, or a vehicle
    folder (menagerie style: DIR/NAME/NAME.xml, as `auvsim vehicle new` writes)."""
    p = Path(name_or_path)
    if p.suffix == ".xml" and p.exists():
        return p
    if p.is_dir():
        inside = p / f"{p.resolve().name}.xml"
        if inside.is_file():
            return inside
        raise VehicleConfigError(f"vehicle folder {p}: no {inside.name} in it (a folder holds NAME/NAME.xml)")
    candidate = MODELS_DIR / str(name_or_path) / f"{name_or_path}.xml"
    if candidate.exists():
        return candidate
    known = sorted(q.stem for q in MODELS_DIR.glob("*/*.xml"))
    raise VehicleConfigError(f"unknown vehicle {str(name_or_path)!r}: not a file, and not one of {known}")


def _parse_autopilot(root: ET.Element, path: Path) -> dict:
    gains = {}
    for el in root.iter("numeric"):
        name = el.get("name") or ""
        if not name.startswith("autopilot_"):
            continue
        key = name[len("autopilot_") :]
        if key not in AUTOPILOT_FIELDS:
            raise VehicleConfigError(f"{path.name}: unknown field {name} (autopilot gains: {list(AUTOPILOT_FIELDS)})")
        try:
            v = [float(x) for x in el.get("data", "").split()]
        except ValueError:
            v = []
        if len(v) != 1 or not np.isfinite(v[0]) or v[0] < 0 or (key == "pitch_max_deg" and not 0 < v[0] <= 90):
            raise VehicleConfigError(
                f"{path.name}: field {name} must be one finite number >= 0"
                f"{' in (0, 90]' if key == 'pitch_max_deg' else ''}, got {el.get('data')!r}"
            )
        gains[key] = v[0]
    if gains and set(gains) != set(AUTOPILOT_FIELDS):
        raise VehicleConfigError(
            f"{path.name}: autopilot gains are all or none; missing {sorted(set(AUTOPILOT_FIELDS) - set(gains))}"
        )
    return gains


def _parse_fields(root: ET.Element, path: Path) -> dict:
    numerics = {}
    for el in root.iter("numeric"):
        name = el.get("name")
        if name is None or not name.startswith("hydro_"):
            continue
        try:
            values = np.array([float(x) for x in el.get("data", "").split()])
        except ValueError as exc:
            raise VehicleConfigError(f"{path.name}: field {name}: not numeric ({exc})") from None
        numerics[name] = values
    unknown = sorted(set(numerics) - set(FIELDS) - set(OPTIONAL_FIELDS))
    if unknown:
        raise VehicleConfigError(f"{path.name}: unknown field(s) {unknown}")
    out = {}
    for name, (count, check, desc) in FIELDS.items():
        if name not in numerics:
            raise VehicleConfigError(f"{path.name}: missing field {name} ({desc})")
        v = numerics[name]
        if v.size != count:
            raise VehicleConfigError(f"{path.name}: field {name} needs {count} value(s), got {v.size}")
        if not np.all(np.isfinite(v)):
            raise VehicleConfigError(f"{path.name}: field {name} is not finite: {v}")
        bad = {
            "pos": v <= 0,
            "nonneg": v < 0,
            "bool": (v != 0) & (v != 1),
            "unit": (v <= 0) | (v > 1),
            "strips": (v < 2) | (v != np.round(v)),
            "any": np.zeros(v.shape, bool),
        }[check]
        if np.any(bad):
            rule = {"pos": "> 0", "nonneg": ">= 0", "bool": "0 or 1", "unit": "in (0, 1]", "strips": "an integer >= 2"}[
                check
            ]
            raise VehicleConfigError(f"{path.name}: field {name} must be {rule}, got {v.tolist()}")
        out[name] = float(v[0]) if count == 1 else v.copy()
    for name, (default, (lo, hi), desc) in OPTIONAL_FIELDS.items():
        v = numerics.get(name, np.array([default]))
        if v.size != 1 or not np.isfinite(v[0]) or not lo <= v[0] <= hi:
            raise VehicleConfigError(
                f"{path.name}: field {name} must be one number in [{lo:g}, {hi:g}] ({desc}), got {v.tolist()}"
            )
        out[name] = float(v[0])
    texts = {
        el.get("name"): el.get("data", "") for el in root.iter("text") if (el.get("name") or "").startswith("hydro_")
    }
    unknown = sorted(set(texts) - set(TEXT_FIELDS))
    if unknown:
        raise VehicleConfigError(f"{path.name}: unknown field(s) {unknown}")
    for name, (allowed, default, desc) in TEXT_FIELDS.items():
        value = texts.get(name, default).strip()
        if value not in allowed:
            raise VehicleConfigError(f"{path.name}: field {name} must be one of {list(allowed)}, got {value!r}")
        out[name] = value
    return out


def load_vehicle(name_or_path: str | Path) -> Vehicle:
    """Load and validate a vehicle file; raises VehicleConfigError naming the bad field."""
    path = resolve_vehicle_path(name_or_path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise VehicleConfigError(f"{path.name}: malformed XML: {exc}") from None
    bodies = root.find("worldbody")
    body = bodies.find("body") if bodies is not None else None
    if body is None:
        raise VehicleConfigError(f"{path.name}: needs a <worldbody><body> describing the vehicle")
    if body.find("joint") is not None or body.find("freejoint") is not None:
        raise VehicleConfigError(f"{path.name}: the vehicle body must not declare a joint (auvsim adds one)")
    inertial = body.find("inertial")
    if inertial is None:
        raise VehicleConfigError(f"{path.name}: body needs an explicit <inertial> (mass, pos, diaginertia)")
    try:
        mass = float(inertial.get("mass", "nan"))
    except ValueError:
        mass = float("nan")
    if not np.isfinite(mass) or mass <= 0:
        raise VehicleConfigError(f"{path.name}: inertial mass must be > 0, got {inertial.get('mass')}")
    hydro = _parse_fields(root, path)
    autopilot = _parse_autopilot(root, path)

    # Let MuJoCo compile the body alone: it checks the inertia and gives us the
    # principal inertia and its orientation exactly as it will simulate them.
    single = ET.Element("mujoco")
    wb = ET.SubElement(single, "worldbody")
    b = _copy(body)
    ET.SubElement(b, "freejoint")
    wb.append(b)
    try:
        model = mujoco.MjModel.from_xml_string(ET.tostring(single, encoding="unicode"))
    except ValueError as exc:
        raise VehicleConfigError(f"{path.name}: MuJoCo rejects the body: {exc}") from None
    m = float(model.body_mass[1])
    r_g_flu = model.body_ipos[1].copy()
    Rq = frames.quat_to_rotmat(model.body_iquat[1])
    I_flu = Rq @ np.diag(model.body_inertia[1]) @ Rq.T
    F = np.diag(frames.FLIP)
    r_g = frames.mj_to_ned(r_g_flu)
    I_g = F @ I_flu @ F
    M_rb = rigid_body_mass_matrix(m, r_g, I_g)
    M_a = hydro["hydro_added_mass"].reshape(6, 6)
    if not np.allclose(M_a, M_a.T, rtol=1e-9, atol=1e-12):
        raise VehicleConfigError(f"{path.name}: field hydro_added_mass is not symmetric")
    M = M_rb + M_a
    eig = np.linalg.eigvalsh(0.5 * (M + M.T))
    if eig.min() <= 0:
        raise VehicleConfigError(
            f"{path.name}: field hydro_added_mass makes M_RB + M_A not positive definite "
            f"(smallest eigenvalue {eig.min():.3g})"
        )
    desc_el = root.find("custom/text[@name='description']")
    return Vehicle(
        name=path.stem,
        path=path,
        body_xml=ET.tostring(body, encoding="unicode"),
        mass_kg=m,
        r_cg_frd_m=r_g,
        inertia_cg_frd=I_g,
        M_rb=M_rb,
        M_a=M_a,
        hydro=hydro,
        description=desc_el.get("data", "") if desc_el is not None else "",
        autopilot=autopilot,
    )


def _copy(el: ET.Element) -> ET.Element:
    return ET.fromstring(ET.tostring(el))
