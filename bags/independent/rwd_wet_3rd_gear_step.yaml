# BMW 320i (CommonRoad parameters_vehicle2), rear drive: parameters for rwd_wet_3rd_gear_step.mcap.
# Written by tools/independent_sim.py from the CommonRoad parameter set (see
# bags/independent/README.md). The gearbox is virtual (the model has none): lossless,
# without engine or driveshaft inertia. The model gives both wheels of an axle the same
# torque and has no driveshaft roll reaction: independent axles, open differentials.
/**:
  ros__parameters:
    vehicle:
      mass_kg: 1093.295                 # m
      wheelbase_m: 2.578913             # a + b
      cg_to_front_axle_m: 1.171747      # L W_r / W at rest
      cg_height_m: 0.5966315            # h_s - static heave
      track_front_m: 1.38684            # T_f
      track_rear_m: 1.36398             # T_r
      tire_radius_m: 0.344              # R_w
      roll_stiffness_front_nm_per_rad: 16600.79 # K_sf T_f^2 / 2 + K_tsf
      roll_stiffness_rear_nm_per_rad: 15621.75 # K_sr T_r^2 / 2 + K_tsr
      wheel_inertia_kgm2: 1.7           # I_y_w
      pitch_frequency_hz: 1.435302      # sqrt(K_theta / I_y_s) / 2 pi
      pitch_damping_ratio: 0.4054808    # C_theta / 2 sqrt(K_theta I_y_s)
    drivetrain:
      layout: rwd                       # T_se = 0.0
      front_axle: independent
      rear_axle: independent
      front_differential: open
      rear_differential: open
      torque_bias_ratio: 1.0
      front_torque_fraction: 0.0
      gear_ratios: [4.23, 2.52, 1.66, 1.22, 1.0]
      gear_efficiencies: [1.0, 1.0, 1.0, 1.0, 1.0]
      reverse_ratio: 4.04
      reverse_efficiency: 1.0
      final_drive_ratio: 3.45
      engine_inertia_kgm2: 0.0
      driveshaft_inertia_kgm2: 0.0
    road:
      friction_coefficient: 1.1739      # the prior: dry (p_dx1)
