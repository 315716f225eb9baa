# pendhil_msgs/msg/LoopTiming: loop timing: lateness of the tick, cycle period, sensor-to-actuator latency
float64 t  # s
float64 lateness  # s
float64 cycle  # s
float64 latency  # s
bool overrun
