# The home position, geodetic and local (MAVLink HOME_POSITION).
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

std_msgs/Header header

geographic_msgs/GeoPoint geo

geometry_msgs/Point position
geometry_msgs/Quaternion orientation
geometry_msgs/Vector3 approach
