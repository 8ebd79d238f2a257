# Torque at the transmission input (engine crankshaft, or motor shaft).
std_msgs/Header header
float64 torque_nm        # [N m], positive drives the vehicle forward
