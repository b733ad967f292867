# Runtime status of a group of ESCs.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

std_msgs/Header header

mavros_msgs/ESCStatusItem[] esc_status
