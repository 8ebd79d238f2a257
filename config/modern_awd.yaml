# A modern all-wheel-drive hatchback: independent suspension on both axles, 40:60 centre
# split, open front and limited-slip rear differential, six speeds, aerodynamic drag and
# rolling resistance included.
/**:
  ros__parameters:
    vehicle:
      mass_kg: 1580.0
      wheelbase_m: 2.64
      cg_to_front_axle_m: 1.05
      cg_height_m: 0.52
      track_front_m: 1.56
      track_rear_m: 1.55
      tire_radius_m: 0.334
      roll_stiffness_front_nm_per_rad: 72000.0
      roll_stiffness_rear_nm_per_rad: 55000.0
      wheel_inertia_kgm2: 1.1
      drag_area_m2: 0.66
    drivetrain:
      layout: awd
      front_axle: independent
      rear_axle: independent
      front_differential: open
      rear_differential: limited_slip
      torque_bias_ratio: 2.5
      front_torque_fraction: 0.4
      gear_ratios: [3.62, 2.19, 1.52, 1.22, 1.0, 0.82]
      gear_efficiencies: [0.94, 0.95, 0.95, 0.96, 0.97, 0.96]
      reverse_ratio: 3.46
      reverse_efficiency: 0.94
      final_drive_ratio: 3.68
      engine_inertia_kgm2: 0.22
      driveshaft_inertia_kgm2: 0.06
    road:
      friction_coefficient: 0.9
      rolling_resistance_coefficient: 0.012
