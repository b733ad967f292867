# A mission item was reached (MAVLink MISSION_ITEM_REACHED).
std_msgs/Header header
uint16 wp_seq
