"""The Snapir sea data is read from ../shared, never copied into the repository.

Every tracked file is checked against the sea files: no tracked file is a copy of one, and no
tracked text holds any of their long numbers, as printed in the CSVs.
A positive control copies one sea file and pastes a few of its rows elsewhere, and both are found."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SNAPIR = ROOT.parent / "shared" / "data" / "snapir_akit"


def _sea_files() -> list[Path]:
    return sorted(p for p in SNAPIR.rglob("*.csv"))


NUMBER = re.compile(rb"-?[0-9]+\.[0-9]+(?:[eE][-+]?[0-9]+)?")


def _long_values(files) -> set:
    """Every number of 12 or more characters in the sea CSVs: such numbers do not occur by chance."""
    return {v for p in files for row in p.read_bytes().splitlines()[1:] for v in row.split(b",") if len(v) >= 12}


def sea_data_in(paths, sea_files) -> list[str]:
    """The paths among `paths` that are a sea file's copy or whose text holds any of its sampled numbers."""
    sea_bytes = {p.read_bytes() for p in sea_files}
    values = _long_values(sea_files)
    found = []
    for path in paths:
        try:
            data = path.read_bytes()
        except OSError:
            continue
        if data in sea_bytes or (b"\0" not in data and not values.isdisjoint(NUMBER.findall(data))):
            found.append(str(path))
    return found


def _tracked() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / name for name in out.decode().split("\0") if name]


@pytest.mark.skipif(not SNAPIR.is_dir(), reason="../shared/data/snapir_akit is not beside the repository")
def test_no_tracked_file_holds_the_sea_data(tmp_path):
    sea = _sea_files()
    assert len(sea) == 20  # trajectories 1-10, DVL and ground truth
    # the check finds a copy and a pasted excerpt
    copy = tmp_path / "copy.csv"
    shutil.copy(sea[0], copy)
    excerpt = tmp_path / "excerpt.py"
    excerpt.write_text("ROWS = '''\n" + "\n".join(sea[1].read_text().splitlines()[200:202]) + "\n'''\n")
    clean = tmp_path / "clean.md"
    clean.write_text("Snapir trajectories 1-10, 400 s each, read from ../shared.\n")
    assert sea_data_in([copy, excerpt, clean], sea) == [str(copy), str(excerpt)]
    assert sea_data_in(_tracked(), sea) == []
