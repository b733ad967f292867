# A geodetic position with an orientation.
# Wire-compatible with upstream geographic_msgs (geographic_info, ROS 1); field names, types, order and constants as there.

GeoPoint position
geometry_msgs/Quaternion orientation
