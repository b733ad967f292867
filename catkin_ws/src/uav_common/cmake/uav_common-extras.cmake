# CMake helpers of the workspace's packages, included by find_package(catkin REQUIRED COMPONENTS uav_common).

# uav_common_add_rostests(): every test/*.test of the calling package as a rostest, and for each
# test/*_node_test.py the devel-space relay catkin_install_python would write (it carries PYTHON_EXECUTABLE, the
# project venv, so rostest runs the test nodes with the venv's packages). The test nodes are not installed: an
# install space holds a package's nodes, not its tests. Call it after catkin_package(), when testing is enabled.
function(uav_common_add_rostests)
  find_package(rostest REQUIRED)
  file(GLOB node_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_node_test.py)
  foreach(PYTHON_SCRIPT ${node_tests})
    get_filename_component(name ${PYTHON_SCRIPT} NAME)
    atomic_configure_file(${catkin_EXTRAS_DIR}/templates/script.py.in
      ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}/${name} @ONLY)
  endforeach()
  file(GLOB rostests CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} test/*.test)
  foreach(t ${rostests})
    add_rostest(${t})
  endforeach()
endfunction()
