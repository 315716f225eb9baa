# pendhil_msgs/msg/Measurement: measured outputs y = [x, theta, F] of eq. (25)
float64 t  # s
float64 x  # m
float64 theta  # rad
float64 force  # N
bool valid
