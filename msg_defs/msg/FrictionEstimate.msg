# FrictionEstimate.msg: the estimator's belief about the road's peak friction
uint8 SOURCE_PRIOR=0
uint8 SOURCE_LOWER_BOUND=1
uint8 SOURCE_PEAK=2
std_msgs/Header header
float64 friction_coefficient   # best estimate of the peak mu: the one the limit and cap use
float64 friction_std           # 1-sigma
float64 lower_bound            # largest |Fx|/Fz shown recently
float64 utilization            # |Fx|/(mu Fz) of the most used driven axle now
uint8 source
