# Update rates of one sensor.
# Wire-compatible with upstream gazebo_msgs (gazebo_ros_pkgs noetic-devel); field names, types, order and constants as there.

string name
float64 sim_update_rate
float64 real_update_rate
float64 fps
