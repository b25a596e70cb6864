"""Vehicle files: parameters reproduce Fossen's REMUS 100, bad files are rejected by field."""

import math
import re

import numpy as np
import pytest

from auvsim.vehicles.loader import MODELS_DIR, VehicleConfigError, load_vehicle


def lamb_added_mass(L, D, rho=1026.0):
    """Fossen's spheroid M_A (diag) from Lamb's k-factors, recomputed here independently."""
    a, b = L / 2, D / 2
    m = 4 / 3 * math.pi * rho * a * b * b
    Ix, Iy = 2 / 5 * m * b * b, 1 / 5 * m * (a * a + b * b)
    e = math.sqrt(1 - (b / a) ** 2)
    lg = math.log((1 + e) / (1 - e))
    alpha0 = 2 * (1 - e * e) / e**3 * (0.5 * lg - e)
    beta0 = 1 / e**2 - (1 - e * e) / (2 * e**3) * lg
    k1, k2 = alpha0 / (2 - alpha0), beta0 / (2 - beta0)
    kp = e**4 * (beta0 - alpha0) / ((2 - e * e) * (2 * e * e - (2 - e * e) * (beta0 - alpha0)))
    return m, np.diag([m * k1, m * k2, m * k2, 0.3 * Ix, kp * Iy, kp * Iy])


@pytest.mark.parametrize("name,L,D", [("remus100_fossen", 1.6, 0.19), ("snapir_a18d", 5.5, 0.53)])
def test_spheroid_mass_and_added_mass(name, L, D):
    v = load_vehicle(name)
    m, M_A = lamb_added_mass(L, D)
    assert v.mass_kg == pytest.approx(m, rel=1e-12)
    np.testing.assert_allclose(v.M_a, M_A, rtol=1e-12, atol=1e-12)


def test_remus_matches_published_figures():
    v = load_vehicle("remus100_fossen")
    # Fossen's REMUS 100 (remus100.py): m = 31.03 kg, M_A ≈ diag(0.839, 29.44, 29.44, 0.0336, 3.426, 3.426)
    assert v.mass_kg == pytest.approx(31.03, abs=0.005)
    np.testing.assert_allclose(np.diag(v.M_a), [0.839, 29.44, 29.44, 0.0336, 3.426, 3.426], rtol=2e-3)
    assert v.weight_n == pytest.approx(v.hydro["hydro_buoyancy"], rel=1e-12)  # neutral
    np.testing.assert_allclose(v.r_cg_frd_m, [0, 0, 0.02])
    # M_RB at CO = Hᵀ diag(m, m, m, Ix, Iy, Iz) H: the CG offset couples surge-pitch and sway-roll
    assert v.M_rb[0, 4] == pytest.approx(v.mass_kg * 0.02)
    assert v.M_rb[1, 3] == pytest.approx(-v.mass_kg * 0.02)
    assert v.M_rb[3, 3] == pytest.approx(2 / 5 * v.mass_kg * 0.095**2 + v.mass_kg * 0.02**2)


def _write_variant(tmp_path, name, pattern, repl):
    text = (MODELS_DIR / name / f"{name}.xml").read_text()
    new, n = re.subn(pattern, repl, text, count=1, flags=re.S)
    assert n == 1, pattern
    p = tmp_path / "variant.xml"
    p.write_text(new)
    return p


@pytest.mark.parametrize(
    "pattern,repl,message",
    [
        (r'mass="31\.029384975800248"', 'mass="-1"', "inertial mass must be > 0"),
        (r'<numeric name="hydro_prop_jmax" data="0.6632"/>', "", "missing field hydro_prop_jmax"),
        (r'hydro_rho" data="1026"', 'hydro_rho" data="0"', "hydro_rho must be > 0"),
        (r'hydro_rudder" data="0.0133 0.5 -0.8"', 'hydro_rudder" data="0.0133 0.5"', "hydro_rudder needs 3"),
        (r'hydro_munk_moments" data="0"', 'hydro_munk_moments" data="0.5"', "hydro_munk_moments must be 0 or 1"),
        (r'(hydro_added_mass" data="\s*)0.8389085933377654 0', r"\g<1>0.8389085933377654 5", "not symmetric"),
        (r'(hydro_added_mass" data="\s*)0.8389085933377654', r"\g<1>-40", "not positive definite"),
        (r'hydro_rho"', 'hydro_rhoo"', "unknown field"),
        (r'hydro_prop_kt" data="0.4566 0.1798"', 'hydro_prop_kt" data="0.4566 abc"', "hydro_prop_kt: not numeric"),
        (
            r'hydro_crossflow_quadrature" data="fossen"',
            'hydro_crossflow_quadrature" data="simpson"',
            "hydro_crossflow_quadrature must be one of ['midpoint', 'fossen'], got 'simpson'",
        ),
        (
            r'hydro_crossflow_strips" data="20"',
            'hydro_crossflow_strips" data="1"',
            "hydro_crossflow_strips must be an integer >= 2",
        ),
        (
            r'hydro_crossflow_strips" data="20"',
            'hydro_crossflow_strips" data="20.5"',
            "hydro_crossflow_strips must be an integer >= 2",
        ),
        (
            r'name="hydro_crossflow_quadrature"',
            'name="hydro_crossflow_rule"',
            "unknown field(s) ['hydro_crossflow_rule']",
        ),
        (
            r'<numeric name="hydro_fin_max_deg"',
            '<numeric name="hydro_hull_sway_lift" data="3"/><numeric name="hydro_fin_max_deg"',
            "hydro_hull_sway_lift must be one number in [0, 2]",
        ),
        (
            r'<numeric name="hydro_fin_max_deg"',
            '<numeric name="hydro_fin_rate_max_degps" data="-1"/><numeric name="hydro_fin_max_deg"',
            "hydro_fin_rate_max_degps must be one number in [0, 1000]",
        ),
        (
            r'<numeric name="hydro_fin_max_deg"',
            '<numeric name="hydro_fin_rate_max_degps" data="nan"/><numeric name="hydro_fin_max_deg"',
            "hydro_fin_rate_max_degps must be one number in [0, 1000]",
        ),
        (
            r'<numeric name="hydro_fin_max_deg"',
            '<numeric name="hydro_fin_drag_cd" data="-0.5"/><numeric name="hydro_fin_max_deg"',
            "hydro_fin_drag_cd must be one number in [0, 5]",
        ),
        (
            r'<numeric name="hydro_fin_max_deg"',
            '<numeric name="hydro_fin_drag_cd" data="1 2"/><numeric name="hydro_fin_max_deg"',
            "hydro_fin_drag_cd must be one number in [0, 5]",
        ),
    ],
)
def test_bad_vehicle_files_name_the_field(tmp_path, pattern, repl, message):
    p = _write_variant(tmp_path, "remus100_fossen", pattern, repl)
    with pytest.raises(VehicleConfigError, match=re.escape(message)):
        load_vehicle(p)


def test_unknown_vehicle_and_malformed_xml(tmp_path):
    with pytest.raises(VehicleConfigError, match="unknown vehicle 'nope'"):
        load_vehicle("nope")
    p = tmp_path / "broken.xml"
    p.write_text("<mujoco><worldbody>")
    with pytest.raises(VehicleConfigError, match="malformed XML"):
        load_vehicle(p)


def test_a_copy_under_another_name_is_a_vehicle(tmp_path):
    """A byte-for-byte copy of a shipped file in another folder and name loads with the same physics and
    autopilot gains (they live in the file), and drives an autopilot."""
    from auvsim.guidance.autopilot import DEFAULT_GAINS, AutopilotGains, gains_for

    src = load_vehicle("snapir_a18d")
    p = tmp_path / "elsewhere" / "myveh.xml"
    p.parent.mkdir()
    p.write_bytes(src.path.read_bytes())
    mine = load_vehicle(p)
    assert mine.name == "myveh"
    np.testing.assert_array_equal(mine.M, src.M)
    assert gains_for(mine) == DEFAULT_GAINS["snapir_a18d"] == AutopilotGains(**src.autopilot)
    # without gains in the file and with an unknown name: a named error
    text = re.sub(r'\s*<numeric name="autopilot_[a-z_]+" data="[^"]*"/>', "", p.read_text())
    q = tmp_path / "nogains.xml"
    q.write_text(text)
    with pytest.raises(ValueError, match="nogains.xml: no autopilot gains"):
        gains_for(load_vehicle(q))


@pytest.mark.parametrize(
    "pattern,repl,message",
    [
        (
            r'autopilot_heading_kp" data="1.2"',
            'autopilot_heading_kp" data="nan"',
            "autopilot_heading_kp must be one finite",
        ),
        (r'<numeric name="autopilot_depth_ki" data="0.001"/>', "", "autopilot gains are all or none"),
        (r'autopilot_pitch_kd"', 'autopilot_pitch_kdd"', "unknown field autopilot_pitch_kdd"),
    ],
)
def test_bad_autopilot_fields_are_named(tmp_path, pattern, repl, message):
    with pytest.raises(VehicleConfigError, match=re.escape(message)):
        load_vehicle(_write_variant(tmp_path, "remus100_fossen", pattern, repl))
