# A chunk of an onboard log file.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

std_msgs/Header header

uint16 id
uint32 offset
uint8[] data
