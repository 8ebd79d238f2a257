# Gillespie's front-drive example car with independent front suspension (ch. 2), in SI.
# W 3100 lb (W_f 1950, W_r 1150), L 105 in, h 19 in, t 60 in, r 12.59 in, N_f 3.70,
# K_phi_f 950 ft-lb/deg, K_phi_r 620 ft-lb/deg, mu 0.62. Gearbox, engine and driveshaft
# inertias are typical values (the book gives none for this car; they change the cap only).
/**:
  ros__parameters:
    vehicle:
      mass_kg: 1406.14              # 3100 lb
      wheelbase_m: 2.667            # 105 in
      cg_to_front_axle_m: 0.989371  # b = L W_r / W
      cg_height_m: 0.4826           # 19 in
      track_front_m: 1.524          # 60 in
      track_rear_m: 1.524
      tire_radius_m: 0.319786       # 12.59 in
      roll_stiffness_front_nm_per_rad: 73798.5   # 950 ft-lb/deg
      roll_stiffness_rear_nm_per_rad: 48163.2    # 620 ft-lb/deg
      wheel_inertia_kgm2: 0.0       # the book's a_x = F_x / M (eq 2-20) neglects wheel inertia
    drivetrain:
      layout: fwd
      front_axle: independent
      rear_axle: solid
      front_differential: open
      rear_differential: open
      torque_bias_ratio: 1.0
      front_torque_fraction: 1.0
      gear_ratios: [3.29, 1.84, 1.21, 0.88, 0.71]
      gear_efficiencies: [0.95, 0.95, 0.96, 0.97, 0.96]
      reverse_ratio: 3.17
      final_drive_ratio: 3.7
      engine_inertia_kgm2: 0.18
      driveshaft_inertia_kgm2: 0.0
    road:
      friction_coefficient: 0.62
