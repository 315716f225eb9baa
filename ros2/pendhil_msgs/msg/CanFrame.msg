# pendhil_msgs/msg/CanFrame: raw CAN frame; rx true = received, false = sent; cls: classification
float64 t  # s
uint32 can_id
uint8 dlc
bool rx
uint8 CLS_OK=0
uint8 CLS_REPEATED=1
uint8 CLS_WRONG_SEQUENCE=2
uint8 CLS_CRC_ERROR=3
uint8 CLS_WRONG_LENGTH=4
uint8 CLS_UNKNOWN_ID=5
uint8 CLS_OUT_OF_ORDER=6
uint8 CLS_AUTH_ERROR=7
uint8 cls
uint8[8] data
