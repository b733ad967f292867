# Static information of one ESC.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

std_msgs/Header header

uint16 failure_flags
uint32 error_count
int32 temperature
