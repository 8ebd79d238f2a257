# A rear-drive pickup with a solid rear axle and a limited-slip differential (TBR 2.0).
/**:
  ros__parameters:
    vehicle:
      mass_kg: 2300.0
      wheelbase_m: 3.68
      cg_to_front_axle_m: 1.55
      cg_height_m: 0.78
      track_front_m: 1.73
      track_rear_m: 1.72
      tire_radius_m: 0.40
      roll_stiffness_front_nm_per_rad: 110000.0
      roll_stiffness_rear_nm_per_rad: 60000.0
      wheel_inertia_kgm2: 2.2
      drag_area_m2: 1.45
    drivetrain:
      layout: rwd
      front_axle: independent
      rear_axle: solid
      front_differential: open
      rear_differential: limited_slip
      torque_bias_ratio: 2.0
      front_torque_fraction: 0.0
      gear_ratios: [4.17, 2.34, 1.52, 1.14, 0.87, 0.69]
      gear_efficiencies: [0.94, 0.95, 0.95, 0.96, 0.97, 0.96]
      reverse_ratio: 3.40
      final_drive_ratio: 3.55
      engine_inertia_kgm2: 0.35
      driveshaft_inertia_kgm2: 0.09
    road:
      friction_coefficient: 0.85
      rolling_resistance_coefficient: 0.013
