cmake_minimum_required(VERSION 3.0.2)
project(geographic_msgs)

# Every interface of the upstream package: wire-compatible stand-ins (same MD5 sums, see tests/test_interface_md5.py).
# agri_uav/interface_packages.py writes CATKIN_IGNORE here when another geographic_msgs is on the system or in the workspace.
find_package(catkin REQUIRED COMPONENTS message_generation std_msgs geometry_msgs)

add_message_files(DIRECTORY msg)


generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs geometry_msgs)
