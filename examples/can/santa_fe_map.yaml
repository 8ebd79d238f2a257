# Signal map for a 2007 Hyundai Santa Fe, DBC hyundai_santafe_2007.dbc of the opendbc package:
# the torque as a percentage of a reference torque, the gear as an enumeration with neutral
# and reverse, and the wheel speeds from two frames (fronts from ESP_WheelSpeed, rears from
# ABS_WheelSpeed: a WheelSpeeds message once both have arrived).

tire_radius_m: 0.3302       # here rather than from --params

engine_torque:
  frame: ECU_Data1
  signal: Torque            # "%", 0.390625 % per bit
  unit: '%'                 # quoted: a bare % is not valid YAML
  reference_torque_nm: 400.0

gear:
  frame: TCU_Data
  signal: CurrentGear       # VAL_ 1087 CurrentGear 7 "R" 0 "N" 1 "1" 2 "2" 3 "3" 4 "4"
  values: {'1': 1, '2': 2, '3': 3, '4': 4, N: 0, R: -1}   # names quoted, raw codes not

wheel_speeds:
  unit: km/h
  front_left: {frame: ESP_WheelSpeed, signal: FrontLeftWheelSpeed}
  front_right: {frame: ESP_WheelSpeed, signal: FrontRightWheelSpeed}
  rear_left: {frame: ABS_WheelSpeed, signal: RearLeftWheelSpeed}
  rear_right: {frame: ABS_WheelSpeed, signal: RearRightWheelSpeed}
