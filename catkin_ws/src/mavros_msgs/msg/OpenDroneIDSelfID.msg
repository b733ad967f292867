# Open Drone ID: free-text self identification.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

uint8 DESC_TYPE_TEXT = 0
uint8 DESC_TYPE_EMERGENCY = 1
uint8 DESC_TYPE_EXTENDED_STATUS = 2

std_msgs/Header header
string id_or_mac
uint8 description_type
string description
