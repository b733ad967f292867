# A geodetic position: latitude, longitude (degrees), altitude (m).
# Wire-compatible with upstream geographic_msgs (geographic_info, ROS 1); field names, types, order and constants as there.

float64 latitude

float64 longitude

float64 altitude
