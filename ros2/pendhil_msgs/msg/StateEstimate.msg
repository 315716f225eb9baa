# pendhil_msgs/msg/StateEstimate: state estimate x-hat, named like /plant/state (the order of eq. (22))
float64 t  # s
float64 x  # m
float64 x_dot  # m/s
float64 theta  # rad
float64 theta_dot  # rad/s
float64 force  # N
float64 force_dot  # N/s
