# Home position (MAVLink HOME_POSITION); position in the local ENU frame.
std_msgs/Header header

geographic_msgs/GeoPoint geo
geometry_msgs/Point position
geometry_msgs/Quaternion orientation
geometry_msgs/Vector3 approach
