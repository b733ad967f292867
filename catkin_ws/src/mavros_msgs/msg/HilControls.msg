# Legacy control outputs for hardware-in-the-loop simulation.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

std_msgs/Header header
float32 roll_ailerons
float32 pitch_elevator
float32 yaw_rudder
float32 throttle
float32 aux1
float32 aux2
float32 aux3
float32 aux4
uint8 mode
uint8 nav_mode
