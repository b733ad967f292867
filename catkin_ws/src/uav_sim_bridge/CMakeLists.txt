cmake_minimum_required(VERSION 3.0.2)
project(uav_sim_bridge)

find_package(catkin REQUIRED COMPONENTS
  rospy uav_common std_msgs geometry_msgs sensor_msgs nav_msgs rosgraph_msgs geographic_msgs mavros_msgs gazebo_msgs)

catkin_python_setup()

catkin_package(CATKIN_DEPENDS rospy uav_common std_msgs geometry_msgs sensor_msgs nav_msgs rosgraph_msgs geographic_msgs
  mavros_msgs gazebo_msgs)

# Relays carry PYTHON_EXECUTABLE (the project venv): pybullet and pymavlink import without activation.
file(GLOB NODE_SCRIPTS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} scripts/*.py)
file(GLOB TEST_NODE_SCRIPTS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} test/*_node_test.py)
catkin_install_python(PROGRAMS ${NODE_SCRIPTS} ${TEST_NODE_SCRIPTS}
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  file(GLOB ROSTESTS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} test/*.test)
  foreach(t ${ROSTESTS})
    add_rostest(${t})
  endforeach()
endif()
