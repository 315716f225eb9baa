# pendhil_msgs/msg/PlantState: true plant state (co-simulation / virtual rig); force F, friction F_fr
float64 t  # s
float64 x  # m
float64 x_dot  # m/s
float64 theta  # rad
float64 theta_dot  # rad/s
float64 force  # N
float64 force_dot  # N/s
float64 p_a  # Pa
float64 p_b  # Pa
float64 friction  # N
