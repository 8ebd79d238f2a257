# Wheel angular speeds, positive when rolling forward.
std_msgs/Header header
float64 front_left       # [rad/s]
float64 front_right      # [rad/s]
float64 rear_left        # [rad/s]
float64 rear_right       # [rad/s]
