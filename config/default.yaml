# The example vehicle of docs/interfaces.md: a 1500 kg rear-drive saloon with a solid rear axle.
/**:
  ros__parameters:
    vehicle:
      mass_kg: 1500.0
      wheelbase_m: 2.7
      cg_to_front_axle_m: 1.2       # Gillespie's b
      cg_height_m: 0.55
      track_front_m: 1.5
      track_rear_m: 1.5
      tire_radius_m: 0.32
      roll_stiffness_front_nm_per_rad: 60000.0
      roll_stiffness_rear_nm_per_rad: 40000.0
      wheel_inertia_kgm2: 1.0         # one wheel with its axle shaft
    drivetrain:
      layout: rwd                     # rwd | fwd | awd
      front_axle: independent         # solid | independent
      rear_axle: solid
      front_differential: open        # open | locked | limited_slip
      rear_differential: open
      torque_bias_ratio: 1.0          # limited_slip only, >= 1
      front_torque_fraction: 0.0      # awd only, 0..1
      gear_ratios: [3.8, 2.2, 1.5, 1.0, 0.8]
      gear_efficiencies: [0.95, 0.95, 0.96, 0.97, 0.96]   # overall eta_tf per gear
      reverse_ratio: 3.5
      final_drive_ratio: 3.45
      engine_inertia_kgm2: 0.2        # engine + transmission input side
      driveshaft_inertia_kgm2: 0.05
    road:
      friction_coefficient: 0.8
