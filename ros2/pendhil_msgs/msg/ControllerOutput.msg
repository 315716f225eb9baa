# pendhil_msgs/msg/ControllerOutput: u = Kp x + w (V rel. neutral); w the integrator; flags pendhil.loop.FLAG_*
float64 t  # s
float64 u_req  # V
float64 u_applied  # V
float64 w  # V
uint32 FLAG_SATURATED=1
uint32 FLAG_ANTIWINDUP=2
uint32 FLAG_HELD=4
uint32 FLAG_RATE_LIMITED=8
uint32 FLAG_SAFE=16
uint32 flags
