cmake_minimum_required(VERSION 3.0.2)
project(uav_sim_bridge)

find_package(catkin REQUIRED COMPONENTS
  rospy uav_common std_msgs geometry_msgs sensor_msgs nav_msgs rosgraph_msgs geographic_msgs mavros_msgs gazebo_msgs
  visualization_msgs)

catkin_python_setup()

catkin_package(CATKIN_DEPENDS rospy uav_common std_msgs geometry_msgs sensor_msgs nav_msgs rosgraph_msgs geographic_msgs
  mavros_msgs gazebo_msgs visualization_msgs)

# Devel-space relays carry PYTHON_EXECUTABLE (the project venv): pybullet and pymavlink import without
# activation. Installed, a node starts with `#!/usr/bin/env python3`: the python3 on PATH must have them.
file(GLOB NODE_SCRIPTS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} scripts/*.py)
catkin_install_python(PROGRAMS ${NODE_SCRIPTS} DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(DIRECTORY launch config urdf DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# The compiled camera renderer (src/fast_render/fast_render.c, docs/fast_renderer.md), loaded by
# uav_sim_bridge.fast_render with ctypes: bit-identical to pybullet's TinyRenderer only with IEEE arithmetic in
# source order, so no -march, no fast-math and no contraction into FMAs; -fno-math-errno only lets sqrtf inline.
add_library(uav_fast_render SHARED src/fast_render/fast_render.c)
set_target_properties(uav_fast_render PROPERTIES C_STANDARD 99 LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/lib)
target_compile_options(uav_fast_render PRIVATE -O3 -ffp-contract=off -fno-fast-math -fno-math-errno -Wall -Wextra)
target_link_libraries(uav_fast_render m)
install(TARGETS uav_fast_render LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  uav_common_add_rostests()  # rostests and their test nodes (devel space only)
endif()
