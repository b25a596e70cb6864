"""Plain `pytest` from the repository root: the root on sys.path (for `tests.*` helpers and `train`).

Property-based tests (hypothesis) run the same examples on every machine, so a CI result is
reproducible; set HYPOTHESIS_PROFILE=explore to draw new examples while developing."""

import os
import sys
from pathlib import Path

from hypothesis import settings

os.environ.setdefault("MUJOCO_GL", "egl")  # before any test imports MuJoCo (offscreen rendering)
ROOT = str(Path(__file__).resolve().parent.parent)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore", max_examples=500)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
