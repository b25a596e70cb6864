"""Fitting the simulation to sea data: DVL timing and noise, vehicle kinematics."""
