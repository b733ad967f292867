# A whole mission with the index of the current item.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

uint16 current_seq
mavros_msgs/Waypoint[] waypoints
