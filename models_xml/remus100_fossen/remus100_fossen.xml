<!--
  REMUS 100, reproduced from Fossen's model (MSS remus100.m / Python Vehicle
  Simulator remus100.py; Fossen, Handbook of Marine Craft Hydrodynamics and
  Motion Control, 2nd ed., 2021). auvsim's validation preset.

  Frames: the MJCF body below is in MuJoCo's FLU body frame (x forward,
  y port, z up) with its origin at the centre of buoyancy CO = CB; every
  hydro_* field is in Fossen's FRD frame at CO, SI units.

  Rigid body: prolate spheroid L = 1.6 m, D = 0.19 m (a = 0.8, b = 0.095),
  rho = 1026 kg/m^3: m = 4/3 pi rho a b^2 = 31.0294 kg, Ix = 2/5 m b^2,
  Iy = Iz = 1/5 m (a^2 + b^2) about the CG, CG at [0, 0, 0.02] m FRD
  (pos="0 0 -0.02" in FLU). W = B (neutral).
  Added mass: diag(m k1, m k2, m k2, 0.3 Ix, k' Iy, k' Iy) with Lamb's
  k-factors of the spheroid (tests/vehicles/test_vehicle.py recomputes them).
  Munk moments: zeroed in C_A, as in Fossen's model.
  Cross-flow: Hoerner's 2-D coefficient at B/2T = 0.5 (1.1977), summed as
  Fossen's crossFlowDrag does (hydro_crossflow_quadrature = "fossen"): 21
  full-weight points x = -L/2 ... +L/2 at dx = L/20. That rule integrates a
  length of L + dx (5 % too much) and is not symmetric about CO (a yaw moment
  in pure sway); it is kept here because this file's purpose is to be
  Fossen's model. Physical vehicles use "midpoint", the integral's midpoint
  rule (auvsim.hydrodynamics.crossflow_points).
  Where this file leaves Fossen's model:
  - auvsim adds the heave/pitch cross-flow: a strip's local heave velocity is
    w - x q and its pitch moment -x dZ (Fossen's crossFlowDrag has sway/yaw
    only; his remus100.py covers heave and pitch by the hull lift and the
    linear damping). It is zero in the level runs of the validation figures.
  - the rigid-body Coriolis term uses the ground velocity (Newton-Euler), and
    the propeller advance speed uses the water-relative speed U_r; both are
    identical to Fossen's model without current.
-->
<mujoco model="remus100_fossen">
  <custom>
    <text name="description" data="REMUS 100 after Fossen (2021): 1.6 m x 0.19 m spheroid, 1525 rpm max"/>
    <numeric name="hydro_rho" data="1026"/>
    <numeric name="hydro_gravity" data="9.81"/>
    <numeric name="hydro_buoyancy" data="304.3982666126004"/>
    <numeric name="hydro_r_cb" data="0 0 0"/>
    <numeric name="hydro_added_mass" data="
      0.8389085933377654 0 0 0 0 0
      0 29.437636615737272 0 0 0 0
      0 0 29.437636615737272 0 0 0
      0 0 0 0.033604823928791674 0 0
      0 0 0 0 3.426210114723614 0
      0 0 0 0 0 3.426210114723614"/>
    <numeric name="hydro_munk_moments" data="0"/>
    <numeric name="hydro_lin_damp_time_constants" data="20 20 20 1"/>
    <numeric name="hydro_lin_damp_zeta" data="0.3 0.8"/>
    <numeric name="hydro_lin_damp_speed_decay" data="3"/>
    <numeric name="hydro_quad_damping" data="0 0 0 0 0 0"/>
    <numeric name="hydro_hull_length" data="1.6"/>
    <numeric name="hydro_hull_diameter" data="0.19"/>
    <numeric name="hydro_hull_ref_area" data="0.2128"/>
    <numeric name="hydro_hull_cd0" data="0.05595961914206819"/>
    <numeric name="hydro_hull_oswald" data="0.7"/>
    <numeric name="hydro_crossflow_cd" data="1.1977"/>
    <numeric name="hydro_crossflow_strips" data="20"/>
    <text name="hydro_crossflow_quadrature" data="fossen"/>
    <numeric name="hydro_rudder" data="0.0133 0.5 -0.8"/>
    <numeric name="hydro_stern_planes" data="0.0133 0.7 -0.8"/>
    <numeric name="hydro_fin_max_deg" data="15"/>
    <numeric name="hydro_fin_time_constant" data="0.1"/>
    <numeric name="hydro_prop_diameter" data="0.14"/>
    <numeric name="hydro_prop_thrust_deduction" data="0.1"/>
    <numeric name="hydro_prop_wake_factor" data="0.944"/>
    <numeric name="hydro_prop_kt" data="0.4566 0.1798"/>
    <numeric name="hydro_prop_kq" data="0.0700 0.0312"/>
    <numeric name="hydro_prop_jmax" data="0.6632"/>
    <numeric name="hydro_prop_max_rpm" data="1525"/>
    <numeric name="hydro_prop_time_constant" data="1.0"/>
    <numeric name="hydro_prop_roll_torque_fraction" data="0.1"/>
    <!-- autopilot gains (SI: rpm per m/s, rad per rad, rad per m ...), tuned by step responses (tests/guidance/test_autopilot.py) -->
    <numeric name="autopilot_speed_kp" data="400.0"/>
    <numeric name="autopilot_speed_ki" data="40.0"/>
    <numeric name="autopilot_heading_kp" data="1.2"/>
    <numeric name="autopilot_heading_ki" data="0.02"/>
    <numeric name="autopilot_heading_kd" data="1.2"/>
    <numeric name="autopilot_depth_kp" data="0.08"/>
    <numeric name="autopilot_depth_ki" data="0.001"/>
    <numeric name="autopilot_pitch_max_deg" data="25.0"/>
    <numeric name="autopilot_pitch_kp" data="1.5"/>
    <numeric name="autopilot_pitch_kd" data="1.0"/>
  </custom>
  <worldbody>
    <body name="vehicle">
      <inertial pos="0 0 -0.02" mass="31.029384975800248"
                diaginertia="0.11201607976263891 4.027769316783752 4.027769316783752"/>
      <geom name="hull" type="ellipsoid" size="0.8 0.095 0.095" contype="0" conaffinity="0" rgba="0.9 0.7 0.1 1"/>
    </body>
  </worldbody>
</mujoco>
