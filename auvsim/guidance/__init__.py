"""Guidance and control: the autopilot, the maneuver library and missions."""
