cmake_minimum_required(VERSION 3.0.2)
project(gazebo_msgs)

# Every interface of the upstream package: wire-compatible stand-ins (same MD5 sums, see tests/test_interface_md5.py).
# agri_uav/interface_packages.py writes CATKIN_IGNORE here when another gazebo_msgs is on the system or in the workspace.
find_package(catkin REQUIRED COMPONENTS message_generation std_msgs geometry_msgs sensor_msgs trajectory_msgs)

add_message_files(DIRECTORY msg)
add_service_files(DIRECTORY srv)

generate_messages(DEPENDENCIES std_msgs geometry_msgs sensor_msgs trajectory_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs geometry_msgs sensor_msgs trajectory_msgs)
