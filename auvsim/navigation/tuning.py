"""The INS/DVL filter tuned to a generated dataset's sensor classes (navigation.filter.NavConfig).

The filter knows the sensors' figures (IMU noise densities and bias instability, DVL per-beam σ,
beam geometry and lever arms, depth σ), not the errors drawn for each trajectory. SI units; lever
arms and beam vectors in body FRD.
"""

from __future__ import annotations

import numpy as np

from auvsim.navigation.filter import NavConfig


def nav_config(cfg) -> NavConfig:
    """Filter tuning that matches a generated dataset's sensors: IMU white noise and biases from its
    IMU figures (auvsim.sensors.imu), DVL per-beam σ, geometry and lever arm, depth σ and lever arm,
    gravity of its vehicle. (The filter knows the sensor classes, not the drawn errors.) cfg: the
    dataset's data.config.DatasetConfig (Dataset.settings)."""
    from auvsim.sensors.dvl import beam_geometry
    from auvsim.sensors.imu import MG
    from auvsim.vehicles.loader import load_vehicle

    imu, dvl, dep = cfg.imu, cfg.dvl.config, cfg.depth
    h = 1.0 / imu.rate_hz
    d2r = np.pi / 180
    if imu.ideal:
        acc_w, gyr_w, ba0, bg0 = 1e-6, 1e-9, 1e-9, 1e-12
    else:
        acc_w, gyr_w = imu.accel_vrw_mps_rth / 60 / np.sqrt(h), imu.gyro_arw_deg_rth * d2r / 60 / np.sqrt(h)
        ba0 = np.hypot(imu.accel_turn_on_bias_mg, imu.accel_bias_instability_mg) * MG
        bg0 = np.hypot(imu.gyro_turn_on_bias_degph, imu.gyro_bias_instability_degph) * d2r / 3600
    tau = imu.bias_correlation_s
    beams, lever = beam_geometry(dvl)
    return NavConfig(
        gravity=load_vehicle(cfg.dataset.vehicle).hydro["hydro_gravity"],
        accel_noise=acc_w,
        gyro_noise=gyr_w,
        accel_bias_rw=(0 if imu.ideal else imu.accel_bias_instability_mg * MG) * np.sqrt(2 / tau),
        gyro_bias_rw=(0 if imu.ideal else imu.gyro_bias_instability_degph * d2r / 3600) * np.sqrt(2 / tau),
        beam_sigma=max(dvl.beam_sigma(), 1e-4) if not dvl.ideal else 1e-4,
        depth_sigma=max(dep.noise_m, 1e-3) if not dep.ideal else 1e-3,
        p0_ba=ba0,
        p0_bg=bg0,
        dvl_beams_b=beams,
        dvl_lever_m=lever,
        depth_lever_m=np.asarray(dep.lever_arm_m, float),
    )
