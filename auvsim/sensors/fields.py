"""What the sensors record, field by field: name -> (unit, frame, description).

Kept apart from the sensor models so that the dataset schema (auvsim.data.schema.field_docs) and the
importers, which store recordings in the same layout, document the fields without loading the
simulator.
"""

#: fields of a DVL record: name -> (unit, frame, description); arrays are [pings, N, ...]
RECORD_FIELDS = {
    "time_s": ("s", "-", "time stamp (measurement time + latency)"),
    "measured_at_s": ("s", "-", "simulation time the measurement refers to (time_s − latency)"),
    "beam_velocity_mps": ("m/s", "beam", "velocity along each beam, NaN where invalid"),
    "beam_range_m": ("m", "beam", "slant range to the seabed, NaN where invalid"),
    "beam_valid": ("1", "beam", "per-beam validity"),
    "velocity_dvl_mps": ("m/s", "DVL", "least-squares velocity from the valid beams, NaN with < 3"),
    "velocity_body_mps": ("m/s", "body FRD", "velocity_dvl rotated with the nominal mounting"),
    "bottom_lock": ("1", "-", "at least 3 valid beams"),
    "error_velocity_mps": ("m/s", "-", "4-beam error velocity, NaN otherwise"),
    "true_velocity_dvl_mps": ("m/s", "DVL", "true velocity of the DVL over ground at measured_at_s"),
    "altitude_m": ("m", "-", "true vertical distance of the DVL above the seabed at measured_at_s"),
    "vdot_b_mps2": ("m/s^2", "body FRD", "truth at time_s: d/dt of the body velocity"),
    "a_inertial_b_mps2": ("m/s^2", "body FRD", "truth at time_s: inertial acceleration in body"),
    "v_b_mps": ("m/s", "body FRD", "truth at time_s: velocity over ground of CO"),
}

#: stored fields of the imu and depth groups: name -> (unit, frame, description)
IMU_FIELDS = {
    "time_s": ("s", "-", "sample time"),
    "specific_force_mps2": ("m/s^2", "body FRD", "measured specific force at the IMU"),
    "angular_rate_radps": ("rad/s", "body FRD", "measured angular rate"),
    "true_specific_force_mps2": ("m/s^2", "body FRD", "true specific force at the IMU"),
    "true_angular_rate_radps": ("rad/s", "body FRD", "true angular rate"),
    "delta_angle_rad": ("rad", "body FRD at the interval start", "rotation increment since the previous sample"),
    "delta_velocity_mps": (
        "m/s",
        "body FRD at the interval start",
        "specific-force integral since the previous sample",
    ),
}
DEPTH_FIELDS = {
    "time_s": ("s", "-", "sample time"),
    "depth_m": ("m", "NED z", "measured depth of the sensor"),
    "true_depth_m": ("m", "NED z", "true depth of the sensor"),
}
