# Runtime status of one ESC.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

std_msgs/Header header

int32 rpm
float32 voltage
float32 current
