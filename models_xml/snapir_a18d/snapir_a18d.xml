<!--
  Snapir-class AUV (modified ECA A18D, about 5.5 m x 0.53 m), built like the
  REMUS 100 preset: no hydrodynamic coefficients of this vehicle are
  published, so this is Fossen's spheroid model scaled to its dimensions.
  Every assumption is listed here.

  Frames: the MJCF body is in MuJoCo's FLU frame (x forward, y port, z up),
  origin at the centre of buoyancy CO; hydro_* fields are FRD at CO, SI units.

  Assumptions
  - Hull: prolate spheroid L = 5.5 m, D = 0.53 m, rho = 1026 kg/m^3:
    m = 4/3 pi rho a b^2 = 829.966 kg, Ix = 2/5 m b^2, Iy = Iz = 1/5 m (a^2+b^2).
    (A real A18D is a cylinder with nose and tail cones; its mass differs.)
  - CG 0.03 m below CB (REMUS: 0.02 m), giving roll/pitch restoring.
  - Slightly positively buoyant, B = 1.003 W, as survey AUVs are trimmed
    (W != B; the depth autopilot holds depth with a small pitch/plane trim).
  - Added mass: Lamb's k-factors of the spheroid, 0.3 Ix in roll (as REMUS);
    Munk moments zeroed in C_A (as REMUS).
  - Linear damping: REMUS structure with the time constants scaled by
    sqrt(5.5/1.6) = 1.854 (Froude time scaling): T_surge = T_sway = T_heave
    = 37.08 s, T_yaw = 1.854 s; same roll/pitch damping ratios.
  - Quadratic roll damping 20 N m s^2 (fins and appendages; REMUS has none).
  - Hull lift/drag and cross-flow: REMUS formulas on the scaled hull
    (S = 0.7 L D, CD0 = 0.42 pi b^2 / S, Hoerner 1.1977, 20 strips).
  - Fitted to the sea kinematics of Snapir trajectories 1-7 (docs/snapir_fit/report.md, made by
    python -m auvsim.calibration.kinematics fit ...; 8-10 only checked): hull side lift
    hydro_hull_sway_lift = 2 (twice the vertical-plane lift slope of the low-aspect-ratio hull
    formula: an effective value at the top of the allowed range that lumps appendages and viscous
    side force), rudder area 1.018 m^2 (0.9 x the previous 1.132 m^2), an effective fin slew-rate
    limit of 10 deg/s (no servo data exist), and a fin drag coefficient hydro_fin_drag_cd = 1 per
    rad^2 (X = -1/2 rho U^2 A cd delta^2 per fin, beside the projection of the fin lift that is
    Fossen's only fin drag). The fin drag is where this model leaves Fossen's: at sea the vehicle
    loses 30-45 % of its speed in a hard turn (surge acceleration std in turns 0.075 m/s^2, the
    model without it 0.043); cd = 1 gives a deflected fin at 25 deg a drag coefficient of 0.19, the
    order of a stalled symmetric foil (about 0.2-0.4 at 20-30 deg). Grid: side lift 1.5/2, rudder
    0.9/1/1.15 x 1.132 m^2, rate 5/10 deg/s, fin cd 0.5/1/1.5.
  - Fins (before the fit): REMUS lift slopes at x = -L/2, +-25 deg, slower actuators (T = 0.2 s).
    Areas are NOT simply scaled: REMUS fins scaled by (5.5/1.6)^2 (2 x 0.0786 m^2
    per pair) let this hull turn at only 2-3 deg/s, while the Snapir sea data
    show U-turns at 12-15 deg/s with the speed falling from 2.7 to about
    1.3 m/s. The rudder area is therefore 6x the scaled value (0.943 m^2 per
    pair; the stern planes keep the scaled 0.157 m^2): an effective control authority
    that reproduces the observed turn rates (full rudder from 2.5 m/s: peak
    15.5 deg/s, settling at 8.7 deg/s and 1.8 m/s), lumping whatever the real
    vehicle uses to turn that tightly into the rudder.
  - Propeller: REMUS Wageningen fit on a 0.35 m propeller; 712 rpm gives a
    steady level speed of 2.80 m/s, the top speed seen in the Snapir sea data
    (tests/dynamics/test_validation.py checks this figure); T_n = 2 s.
-->
<mujoco model="snapir_a18d">
  <custom>
    <text name="description" data="Snapir-class AUV (A18D-like): 5.5 m x 0.53 m spheroid model, 2.8 m/s top speed, turns at up to 15 deg/s"/>
    <numeric name="hydro_rho" data="1026"/>
    <numeric name="hydro_gravity" data="9.81"/>
    <numeric name="hydro_buoyancy" data="8166.3944305600135"/>
    <numeric name="hydro_r_cb" data="0 0 0"/>
    <numeric name="hydro_added_mass" data="
      16.21635417676133 0 0 0 0 0
      0 798.7532167662412 0 0 0 0
      0 0 798.7532167662412 0 0 0
      0 0 0 6.994125255866371 0 0
      0 0 0 0 1127.2729125075525 0
      0 0 0 0 0 1127.2729125075525"/>
    <numeric name="hydro_munk_moments" data="0"/>
    <numeric name="hydro_lin_damp_time_constants" data="37.08 37.08 37.08 1.854"/>
    <numeric name="hydro_lin_damp_zeta" data="0.3 0.8"/>
    <numeric name="hydro_lin_damp_speed_decay" data="3"/>
    <numeric name="hydro_quad_damping" data="0 0 0 20 0 0"/>
    <numeric name="hydro_hull_length" data="5.5"/>
    <numeric name="hydro_hull_diameter" data="0.53"/>
    <numeric name="hydro_hull_ref_area" data="2.0405"/>
    <numeric name="hydro_hull_cd0" data="0.045410293810979746"/>
    <numeric name="hydro_hull_oswald" data="0.7"/>
    <numeric name="hydro_crossflow_cd" data="1.1977"/>
    <numeric name="hydro_crossflow_strips" data="40"/>
    <numeric name="hydro_rudder" data="1.01839 0.5 -2.75"/>
    <numeric name="hydro_stern_planes" data="0.157158203125 0.7 -2.75"/>
    <numeric name="hydro_hull_sway_lift" data="2"/>
    <numeric name="hydro_fin_rate_max_degps" data="10"/>
    <numeric name="hydro_fin_drag_cd" data="1"/>
    <numeric name="hydro_fin_max_deg" data="25"/>
    <numeric name="hydro_fin_time_constant" data="0.2"/>
    <numeric name="hydro_prop_diameter" data="0.35"/>
    <numeric name="hydro_prop_thrust_deduction" data="0.1"/>
    <numeric name="hydro_prop_wake_factor" data="0.944"/>
    <numeric name="hydro_prop_kt" data="0.4566 0.1798"/>
    <numeric name="hydro_prop_kq" data="0.0700 0.0312"/>
    <numeric name="hydro_prop_jmax" data="0.6632"/>
    <numeric name="hydro_prop_max_rpm" data="712"/>
    <numeric name="hydro_prop_time_constant" data="2.0"/>
    <numeric name="hydro_prop_roll_torque_fraction" data="0.1"/>
    <!-- autopilot gains (SI: rpm per m/s, rad per rad, rad per m ...), tuned by step responses (tests/guidance/test_autopilot.py) -->
    <numeric name="autopilot_speed_kp" data="200.0"/>
    <numeric name="autopilot_speed_ki" data="10.0"/>
    <numeric name="autopilot_heading_kp" data="1.5"/>
    <numeric name="autopilot_heading_ki" data="0.01"/>
    <numeric name="autopilot_heading_kd" data="4.0"/>
    <numeric name="autopilot_depth_kp" data="0.05"/>
    <numeric name="autopilot_depth_ki" data="0.0005"/>
    <numeric name="autopilot_pitch_max_deg" data="20.0"/>
    <numeric name="autopilot_pitch_kp" data="1.5"/>
    <numeric name="autopilot_pitch_kd" data="2.0"/>
  </custom>
  <worldbody>
    <body name="vehicle">
      <inertial pos="0 0 -0.03" mass="829.9662104979673"
                diaginertia="23.313750852887903 1266.9807688046194 1266.9807688046194"/>
      <geom name="hull" type="ellipsoid" size="2.75 0.265 0.265" contype="0" conaffinity="0" rgba="0.95 0.95 0.2 1"/>
    </body>
  </worldbody>
</mujoco>
