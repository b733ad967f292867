# One contact between two collision geometries.
# Wire-compatible with upstream gazebo_msgs (gazebo_ros_pkgs noetic-devel); field names, types, order and constants as there.

string info
string collision1_name
string collision2_name
geometry_msgs/Wrench[] wrenches
geometry_msgs/Wrench total_wrench
geometry_msgs/Vector3[] contact_positions
geometry_msgs/Vector3[] contact_normals
float64[] depths
