"""`auvsim vehicle new`: a vehicle from dimensions reproduces Fossen's REMUS 100 with REMUS's
dimensions, Lamb's added mass at any size, flies, and refuses or warns by name."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from auvsim.cli import main as auvsim
from auvsim.data import generate as datagen
from auvsim.data.config import load_preset
from auvsim.data.reader import open_dataset
from auvsim.vehicles.loader import load_vehicle
from tests.vehicles.test_vehicle import lamb_added_mass

#: fields where a vehicle from dimensions leaves REMUS's file by design (module doc of
#: auvsim/vehicles/dimensions.py): the cross-flow quadrature (Fossen's 21-point rule there)
DIFFERENT_BY_DESIGN = {"hydro_crossflow_strips", "hydro_crossflow_quadrature"}


def _new(tmp_path, capsys, *args):
    rc = auvsim(["vehicle", "new", *args, "--out", str(tmp_path)])
    out = capsys.readouterr()
    return rc, out


def test_remus_dimensions_give_fossens_remus(tmp_path, capsys):
    rc, out = _new(tmp_path, capsys, "remus_like", "--length-m", "1.6", "--diameter-m", "0.19")
    assert rc == 0, out.err
    summary = json.loads(out.out)
    assert summary["warnings"] == []
    ours, ref = load_vehicle(tmp_path / "remus_like"), load_vehicle("remus100_fossen")  # the folder is a vehicle
    assert ours.mass_kg == pytest.approx(ref.mass_kg, rel=1e-12)
    np.testing.assert_allclose(ours.inertia_cg_frd, ref.inertia_cg_frd, rtol=1e-12)
    np.testing.assert_allclose(ours.r_cg_frd_m, ref.r_cg_frd_m, atol=1e-15)
    for k, v in ref.hydro.items():
        if k in DIFFERENT_BY_DESIGN:
            continue
        assert k in ours.hydro, k
        if isinstance(v, str):
            assert ours.hydro[k] == v, k
        else:
            np.testing.assert_allclose(ours.hydro[k], v, rtol=1e-9, atol=1e-12, err_msg=k)
    assert ours.hydro["hydro_crossflow_quadrature"] == "midpoint"
    assert ours.autopilot == pytest.approx(ref.autopilot, rel=1e-12)
    readme = (tmp_path / "remus_like" / "README.md").read_text()
    assert "Lamb" in readme and "1.6" in readme and "top speed" in readme


@pytest.mark.parametrize("L, D", [(5.5, 0.53), (3.0, 0.32)])
def test_mass_and_added_mass_are_lambs_spheroid_at_any_size(tmp_path, capsys, L, D):
    rc, out = _new(tmp_path, capsys, "v", "--length-m", str(L), "--diameter-m", str(D))
    assert rc == 0, out.err
    v = load_vehicle(tmp_path / "v" / "v.xml")
    m, M_A = lamb_added_mass(L, D)
    assert v.mass_kg == pytest.approx(m, rel=1e-12)
    np.testing.assert_allclose(v.M_a, M_A, rtol=1e-12, atol=1e-12)
    assert v.hydro["hydro_buoyancy"] == pytest.approx(m * 9.81, rel=1e-12)


def test_a_new_vehicle_flies_a_generated_mission(tmp_path, capsys):
    rc, out = _new(tmp_path, capsys, "mid", "--length-m", "3.0", "--diameter-m", "0.32")
    assert rc == 0, out.err
    cfg = load_preset("quick")
    cfg["dataset"].update({"trajectories": 1, "duration_s": 60.0, "batch_size": 1, "vehicle": str(tmp_path / "mid")})
    p = tmp_path / "d.h5"
    datagen.generate(cfg, p, progress=False)
    with open_dataset(p) as ds:
        tr = ds.load("000000", groups=("truth",))["truth"]
        assert ds.config["dataset"]["vehicle"] == str(tmp_path / "mid")
        xml = (tmp_path / "mid" / "mid.xml").read_bytes()
        assert ds.file.attrs["vehicle_xml"].encode() == xml  # the dataset carries its vehicle
        assert ds.file.attrs["vehicle_sha256"] == hashlib.sha256(xml).hexdigest()
    speed = np.linalg.norm(tr["v_b_mps"], axis=1)
    assert 0.5 < speed[-1000:].mean() < 3.5  # it holds a commanded speed


def test_bad_dimensions_are_refused_and_trim_is_warned(tmp_path, capsys):
    for args, message in (
        (["x", "--length-m", "-1", "--diameter-m", "0.2"], "--length-m: must be a positive number"),
        (["x", "--length-m", "0.2", "--diameter-m", "0.5"], "must exceed --diameter-m"),
        (["bad/name", "--length-m", "2", "--diameter-m", "0.2"], "letters, digits"),
    ):
        rc, out = _new(tmp_path, capsys, *args)
        assert rc == 2 and message in out.err and "Traceback" not in out.err, out.err
    assert not (tmp_path / "x").exists()
    rc, out = _new(tmp_path, capsys, "heavy", "--length-m", "2", "--diameter-m", "0.2", "--mass-kg", "60")
    assert rc == 0 and "beyond the 2 %" in out.err
    rc, out = _new(tmp_path, capsys, "heavy", "--length-m", "2", "--diameter-m", "0.2")
    assert rc == 2 and "pass --overwrite" in out.err
    rc, out = _new(tmp_path, capsys, "top", "--length-m", "2", "--diameter-m", "0.2", "--cg-below-cb-m", "-0.01")
    assert rc == 0 and "not below the CB" in out.err
