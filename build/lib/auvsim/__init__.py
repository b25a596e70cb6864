"""auvsim: MuJoCo AUV dynamics with Fossen hydrodynamics, for DVL-based navigation research.

Conventions (see auvsim.frames): NED world, FRD body, SI units, angles in rad
unless a name says _deg.
"""
__version__ = "0.1.0"

from .vehicle import Vehicle, VehicleConfigError, load_vehicle  # noqa: F401
from .world import SimulationDiverged, World  # noqa: F401
