# Pose and twist of one model.
# Wire-compatible with upstream gazebo_msgs (gazebo_ros_pkgs noetic-devel); field names, types, order and constants as there.

string model_name
geometry_msgs/Pose pose
geometry_msgs/Twist twist
string reference_frame
