"""The wheel: vehicles inside, no bare top-level `train`, the `auvsim` command working outside the checkout."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"  # a copy, so that the build leaves nothing in the checkout
    for name in ("auvsim", "train", "models_xml"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(src),
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(tmp / "dist"),
            "-q",
        ],
        capture_output=True,
        text=True,
    )
    if r.returncode != 0 and "No module named" in r.stderr and "setuptools" in r.stderr:
        pytest.skip("setuptools is not installed in this environment (needed to build the wheel offline)")
    assert r.returncode == 0, r.stderr
    wheel = next((tmp / "dist").glob("auvsim-*.whl"))
    site = tmp / "site"
    r = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--target", str(site), str(wheel), "-q"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    elsewhere = tmp / "elsewhere"
    elsewhere.mkdir()
    # only the installed copy on the path: not the checkout, not its editable install
    env = {**os.environ, "PYTHONPATH": str(site), "PYTHONNOUSERSITE": "1"}
    return site, elsewhere, env


def test_wheel_holds_the_vehicles_and_no_top_level_train(installed):
    site, elsewhere, env = installed
    assert (site / "auvsim" / "models_xml" / "snapir_a18d" / "snapir_a18d.xml").exists()
    assert (site / "auvsim" / "models_xml" / "remus100_fossen" / "README.md").exists()
    assert not (site / "train").exists() and not (site / "experiments").exists()
    assert (site / "auvsim" / "training" / "pipeline.py").exists()
    assert (site / "auvsim" / "guidance" / "missions" / "survey.toml").exists()
    assert (site / "bin" / "auvsim").exists()


def test_installed_auvsim_validates_from_another_directory(installed):
    site, elsewhere, env = installed
    code = (
        "import json, auvsim, auvsim.vehicles.loader as v; from auvsim.cli import main;"
        "assert str(auvsim.__file__).startswith(%r), auvsim.__file__;"
        "print(sorted(q.stem for q in v.MODELS_DIR.glob('*/*.xml')));"
        "raise SystemExit(main(['validate', 'remus100_fossen']))"
    ) % str(site)
    r = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "['remus100_fossen', 'snapir_a18d']" in r.stdout
    assert '"turning_diameter_m": 49.1' in r.stdout
    r = subprocess.run([sys.executable, "-c", "import train"], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert r.returncode != 0 and "No module named 'train'" in r.stderr


def test_installed_auvsim_generates_a_dataset_from_another_directory(installed):
    site, elsewhere, env = installed
    code = (
        "from auvsim.cli import main; raise SystemExit(main(['generate', '--preset', 'quick', '--trajectories', "
        "'2', '--duration', '5', '--out', 'x.h5', '-q']))"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (elsewhere / "x.h5").stat().st_size > 0 and '"trajectories": 2' in r.stdout


def test_installed_training_runs_as_a_module_from_another_directory(installed):
    """`python -m auvsim.training` runs from an install; `auvsim experiments`, a tool of the checkout's
    experiments/, says so instead of a traceback."""
    site, elsewhere, env = installed
    r = subprocess.run(
        [sys.executable, "-m", "auvsim.training", "--help"], cwd=elsewhere, env=env, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert "pretrain" in r.stdout and "finetune" in r.stdout
    code = "from auvsim.cli import main; raise SystemExit(main(['experiments', 'report']))"
    r = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert r.returncode == 2 and "runs from a checkout" in r.stderr and "Traceback" not in r.stderr
