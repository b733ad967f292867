# Open Drone ID: operator location update.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

std_msgs/Header header
int32 operator_latitude
int32 operator_longitude
float32 operator_altitude_geo
