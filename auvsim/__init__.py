"""auvsim: MuJoCo AUV dynamics with Fossen hydrodynamics, for DVL-based navigation research.

Conventions (see auvsim.frames): NED world, FRD body, SI units, angles in rad
unless a name says _deg.
"""

import os as _os
import sys as _sys

__version__ = "0.1.0"

# MuJoCo picks its OpenGL backend when it is first imported; without a display, GLFW (its
# default) aborts the process in offscreen rendering, so headless Linux machines get EGL.
if (
    _sys.platform.startswith("linux")
    and "MUJOCO_GL" not in _os.environ
    and not _os.environ.get("DISPLAY")
    and not _os.environ.get("WAYLAND_DISPLAY")
):
    _os.environ["MUJOCO_GL"] = "egl"

_LAZY = {
    "Vehicle": "vehicles.loader",
    "VehicleConfigError": "vehicles.loader",
    "load_vehicle": "vehicles.loader",
    "SimulationDiverged": "dynamics.world",
    "World": "dynamics.world",
}


def __getattr__(name):
    """auvsim.World etc. on first use, so that reading a dataset does not import MuJoCo."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'auvsim' has no attribute {name!r}")
