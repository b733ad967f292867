cmake_minimum_required(VERSION 3.0.2)
project(drone_ml_main)

find_package(catkin REQUIRED COMPONENTS
  rospy uav_common message_generation std_msgs geometry_msgs sensor_msgs geographic_msgs mavros_msgs gazebo_msgs
  diagnostic_msgs)

catkin_python_setup()

add_message_files(DIRECTORY msg FILES DroneState.msg ControlDebug.msg EpisodeStatus.msg)
generate_messages(DEPENDENCIES std_msgs geometry_msgs geographic_msgs diagnostic_msgs)

catkin_package(CATKIN_DEPENDS message_runtime rospy uav_common std_msgs geometry_msgs sensor_msgs geographic_msgs
  mavros_msgs gazebo_msgs diagnostic_msgs)

# Every node keeps its thesis file name; the devel-space relay catkin writes carries PYTHON_EXECUTABLE (the project
# venv), so rosrun/roslaunch find torch, pybullet and OpenCV without any activation step. Installed, a node starts
# with `#!/usr/bin/env python3`: the python3 on PATH (the activated venv) must have them.
file(GLOB NODE_SCRIPTS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} scripts/*.py)
catkin_install_python(PROGRAMS ${NODE_SCRIPTS} DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(DIRECTORY launch config segmentation_model DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
  PATTERN "dataset" EXCLUDE)

if(CATKIN_ENABLE_TESTING)
  uav_common_add_rostests()  # rostests and their test nodes (devel space only)
endif()
