# All contacts a contact sensor saw.
# Wire-compatible with upstream gazebo_msgs (gazebo_ros_pkgs noetic-devel); field names, types, order and constants as there.

Header header
gazebo_msgs/ContactState[] states
