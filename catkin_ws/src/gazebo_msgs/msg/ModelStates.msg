# Poses and twists of every model.
# Wire-compatible with upstream gazebo_msgs (gazebo_ros_pkgs noetic-devel); field names, types, order and constants as there.

string[] name
geometry_msgs/Pose[] pose
geometry_msgs/Twist[] twist
