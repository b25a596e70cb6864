"""Vehicle dynamics: Fossen hydrodynamics (numpy and compiled), the MuJoCo world, simulation, truth, reference solutions."""
