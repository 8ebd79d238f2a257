# Signal map for a Toyota powertrain bus, DBC toyota_nodsu_pt_generated of the opendbc package
# (docs/inputs.md walks through it). Used by `tract import-can --map` and `tract_can_bridge`.
#
# The DBC lines it relies on:
#   BO_ 705 GAS_PEDAL: 8 XXX
#    SG_ ETQREAL : 31|16@0- (0.03125,0) [0|0] "Nm" XXX
#   BO_ 956 GEAR_PACKET: 8 XXX
#    SG_ SPORT_GEAR : 38|3@0+ (1,0) [0|7] "" XXX
#   VAL_ 956 SPORT_GEAR 1 "S1" 2 "S2" 3 "S3" 4 "S4" 5 "S5" 6 "S6" ;
#   BO_ 170 WHEEL_SPEEDS: 8 XXX
#    SG_ WHEEL_SPEED_FR : 7|16@0+ (0.01,-67.67) [0|250] "km/h" XXX   (and FL, RR, RL)

engine_torque:
  frame: GAS_PEDAL          # by name, or by id: 705 or 0x2C1
  signal: ETQREAL           # the engine's actual torque
  unit: N*m

gear:
  frame: 0x3BC              # GEAR_PACKET, by id
  signal: SPORT_GEAR
  values: {S1: 1, S2: 2, S3: 3, S4: 4, S5: 5, S6: 6}   # DBC value name -> gear index

wheel_speeds:
  frame: WHEEL_SPEEDS       # all four wheels in one frame
  unit: km/h                # converted with the tire radius: --params FILE or tire_radius_m
  front_left: WHEEL_SPEED_FL
  front_right: WHEEL_SPEED_FR
  rear_left: WHEEL_SPEED_RL
  rear_right: {signal: WHEEL_SPEED_RR, sign: 1}        # the long form; sign -1 flips a wheel
