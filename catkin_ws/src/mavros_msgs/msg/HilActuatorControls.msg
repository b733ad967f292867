# Actuator outputs for hardware-in-the-loop simulation.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

std_msgs/Header header
float32[16] controls
uint8 mode
uint64 flags
