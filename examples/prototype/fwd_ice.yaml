# Gillespie's front-drive car (config/gillespie_fwd.yaml, open differential) with wheel
# inertia, on ice: the estimator believes mu 0.1, the truth of fwd_ice.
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
      wheel_inertia_kgm2: 0.63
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
      friction_coefficient: 0.1
    controller:                     # read by `tract prototype` only; the node ignores it
      target_slip: 0.1              # driven-wheel slip ratio cap+slip holds
      kp_nm: 150.0                  # N m of trim per unit slip above the target
      ki_nm_per_s: 600.0            # N m of trim per unit slip above the target, per second
