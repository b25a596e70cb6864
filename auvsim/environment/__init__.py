"""The water around the vehicle: ocean current, waves, seabed (all NED, SI)."""
