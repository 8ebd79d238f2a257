# Largest transmission-input torque the driven wheels can put on the road.
std_msgs/Header header
float64 max_torque_nm    # [N m] largest transmission-input torque that keeps the driven
                         # wheels within the traction limit in the engaged gear
bool active              # true when the latest measured torque exceeds max_torque_nm
