# Vibration levels and accelerometer clipping counts.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

std_msgs/Header header

geometry_msgs/Vector3 vibration
float32[3] clipping
