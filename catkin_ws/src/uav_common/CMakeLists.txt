cmake_minimum_required(VERSION 3.0.2)
project(uav_common C)

find_package(catkin REQUIRED COMPONENTS rospy std_msgs sensor_msgs)

catkin_python_setup()

# The extras give the workspace's packages uav_common_add_rostests().
catkin_package(CATKIN_DEPENDS rospy std_msgs sensor_msgs CFG_EXTRAS uav_common-extras.cmake)

# The LD_PRELOAD shim that keeps roscpp programs' servers (libxmlrpcpp binds INADDR_ANY whatever ROS_IP says) on
# loopback unless the user opted in to the network (src/loopback_bind.c, docs/network.md). Plain C, no
# machine-specific flags: the same build runs in the Docker image. Only bind() is exported.
add_library(uav_loopback_bind SHARED src/loopback_bind.c)
set_target_properties(uav_loopback_bind PROPERTIES C_VISIBILITY_PRESET hidden)
target_compile_options(uav_loopback_bind PRIVATE -Wall -Wextra)
target_link_libraries(uav_loopback_bind ${CMAKE_DL_LIBS})
install(TARGETS uav_loopback_bind LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

# setup.sh (and so setup.bash, setup.zsh) preloads the shim and makes loopback the default ROS_IP.
catkin_add_env_hooks(50.uav_loopback_bind SHELLS sh DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/env-hooks)
