# Gillespie's rear-drive car with wheel inertia (as rwd_dry.yaml) on ice: the estimator
# believes mu 0.1, the truth of rwd_ice.
/**:
  ros__parameters:
    vehicle:
      mass_kg: 1791.69              # 3950 lb
      wheelbase_m: 2.7432           # 108 in
      cg_to_front_axle_m: 1.28479   # b = L W_r / W
      cg_height_m: 0.5334           # 21 in
      track_front_m: 1.4986         # 59 in
      track_rear_m: 1.4986
      tire_radius_m: 0.3302         # 13 in
      roll_stiffness_front_nm_per_rad: 89335.0   # 1150 ft-lb/deg
      roll_stiffness_rear_nm_per_rad: 21751.1    # 280 ft-lb/deg
      wheel_inertia_kgm2: 0.63
    drivetrain:
      layout: rwd
      front_axle: independent
      rear_axle: solid
      front_differential: open
      rear_differential: open
      torque_bias_ratio: 1.0
      front_torque_fraction: 0.0
      gear_ratios: [3.5, 2.14, 1.36, 1.0, 0.78]
      gear_efficiencies: [0.95, 0.95, 0.96, 0.97, 0.96]
      reverse_ratio: 3.39
      final_drive_ratio: 2.9
      engine_inertia_kgm2: 0.25
      driveshaft_inertia_kgm2: 0.03
    road:
      friction_coefficient: 0.1
    controller:                     # read by `tract prototype` only; the node ignores it
      target_slip: 0.1              # driven-wheel slip ratio cap+slip holds
      kp_nm: 150.0                  # N m of trim per unit slip above the target
      ki_nm_per_s: 600.0            # N m of trim per unit slip above the target, per second
