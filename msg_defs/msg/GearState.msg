# Engaged gear.
int8 NEUTRAL=0
int8 REVERSE=-1
std_msgs/Header header
int8 gear                # 1..N forward gear index; 0 neutral; -1 reverse
