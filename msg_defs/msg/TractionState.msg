# How close the driven wheels are to their traction limit.
uint8 STATUS_OK=0
uint8 STATUS_STALE=1     # an input is older than its timeout, or has not arrived yet
uint8 STATUS_INVALID=2   # the latest input was rejected (NaN, out of range, unknown gear)
std_msgs/Header header
float64 drive_force_n    # [N] tractive force the current torque and gear put on the ground
float64 traction_limit_n # [N] largest tractive force the driven wheels can transmit now
float64 margin           # 1 - drive_force_n / traction_limit_n; negative beyond the limit
float64 speed_mps        # [m/s] vehicle speed estimate
float64 accel_mps2       # [m/s^2] longitudinal acceleration used for load transfer
float64 friction_coefficient
float64[4] slip_ratio    # front_left, front_right, rear_left, rear_right
uint8 status
