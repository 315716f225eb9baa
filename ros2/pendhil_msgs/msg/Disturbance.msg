# pendhil_msgs/msg/Disturbance: external disturbance inputs: force F_dist and torque tau_dist
float64 t  # s
float64 f_dist  # N
float64 tau_dist  # N*m
