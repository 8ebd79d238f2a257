# Expected tire normal loads.
std_msgs/Header header
float64 front_left       # [N]
float64 front_right      # [N]
float64 rear_left        # [N]
float64 rear_right       # [N]
