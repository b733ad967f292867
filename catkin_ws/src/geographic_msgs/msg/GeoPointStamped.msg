# A geodetic position with a header.
# Wire-compatible with upstream geographic_msgs (geographic_info, ROS 1); field names, types, order and constants as there.

Header header
geographic_msgs/GeoPoint position
