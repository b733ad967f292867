# The mission as the FCU holds it (mavros/mission/waypoints, latched).
uint16 current_seq
mavros_msgs/Waypoint[] waypoints
