cmake_minimum_required(VERSION 3.0.2)
project(drone_ml_main)

find_package(catkin REQUIRED COMPONENTS
  rospy uav_common message_generation std_msgs geometry_msgs sensor_msgs geographic_msgs mavros_msgs gazebo_msgs)

catkin_python_setup()

add_message_files(DIRECTORY msg FILES DroneState.msg)
generate_messages(DEPENDENCIES std_msgs geometry_msgs geographic_msgs)

catkin_package(CATKIN_DEPENDS message_runtime rospy uav_common std_msgs geometry_msgs sensor_msgs geographic_msgs
  mavros_msgs gazebo_msgs)

# Every node keeps its thesis file name; the relay catkin writes carries PYTHON_EXECUTABLE (the project venv),
# so rosrun/roslaunch find torch, pybullet and OpenCV without any activation step.
file(GLOB NODE_SCRIPTS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} scripts/*.py)
file(GLOB TEST_NODE_SCRIPTS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} test/*_node_test.py)
catkin_install_python(PROGRAMS ${NODE_SCRIPTS} ${TEST_NODE_SCRIPTS}
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(DIRECTORY launch config segmentation_model DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
  PATTERN "dataset" EXCLUDE)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  file(GLOB ROSTESTS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} test/*.test)
  foreach(t ${ROSTESTS})
    add_rostest(${t})
  endforeach()
endif()
