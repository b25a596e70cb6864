"""Sensor models on the simulation grid: DVL (Janus beams), IMU, depth."""
