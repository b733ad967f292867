# Open Drone ID: operator identification.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

uint8 ID_TYPE_CAA = 0

std_msgs/Header header
string id_or_mac
uint8 operator_id_type
string operator_id
