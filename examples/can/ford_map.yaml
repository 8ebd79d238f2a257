# Signal map for a Ford / Lincoln powertrain bus, DBC ford_lincoln_base_pt.dbc of the opendbc
# package: the torque measured at the transmission input, the engaged gear as an enumeration,
# the wheel speeds already in rad/s (no tire radius needed). Their "Fault" and "Unknown" codes
# are DBC value names: such values are not used, and counted.

engine_torque: {frame: VehicleOperatingModes, signal: TrnAin_Tq_Actl}   # N m, offset -500

gear:
  frame: PowertrainData_10
  signal: GearPos_D_Actl
  values: {Neutral: 0, First: 1, Second: 2, Third: 3, Fourth: 4, Fifth: 5, Sixth: 6,
           Reverse: -1}

wheel_speeds:
  frame: WheelSpeed
  unit: rad/s
  front_left: WhlFl_W_Meas
  front_right: WhlFr_W_Meas
  rear_left: WhlRl_W_Meas
  rear_right: WhlRr_W_Meas
