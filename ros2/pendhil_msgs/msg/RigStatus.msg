# pendhil_msgs/msg/RigStatus: the rig's RigStatus frames as the controller received and used them; state 0 INIT, 1 SAFE, 2 ACTIVE, 3 FAULT; cls the frame's E2E class
float64 t  # s
float64 valve_applied  # V
float64 uptime  # s
uint32 cmd_errors
uint8 STATE_INIT=0
uint8 STATE_SAFE=1
uint8 STATE_ACTIVE=2
uint8 STATE_FAULT=3
uint8 state
uint8 counter
uint8 CLS_OK=0
uint8 CLS_REPEATED=1
uint8 CLS_WRONG_SEQUENCE=2
uint8 CLS_CRC_ERROR=3
uint8 CLS_WRONG_LENGTH=4
uint8 CLS_UNKNOWN_ID=5
uint8 CLS_OUT_OF_ORDER=6
uint8 CLS_AUTH_ERROR=7
uint8 cls
bool end_stop_neg
bool end_stop_pos
bool over_pressure
bool cmd_timeout
bool cmd_e2e_error
bool sensor_fault
