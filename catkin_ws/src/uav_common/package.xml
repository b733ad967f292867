<?xml version="1.0"?>
<package format="3">
  <name>uav_common</name>
  <version>0.1.0</version>
  <description>
    The few pieces both the thesis package (drone_ml_main) and the simulator (uav_sim_bridge) need,
    so the thesis package runs without the simulator: frame conventions and conversions (REP-103/105),
    sensor_msgs image and point-cloud conversions, and the thesis's target layouts (scenarios); plus the bind()
    shim its env hook preloads so roscpp programs listen on loopback unless ROS_IP/ROS_HOSTNAME opts in to the
    network (docs/network.md), and uav_common.listening, which lists a process tree's sockets beyond loopback.
  </description>
  <maintainer email="dev@agri-uav.invalid">agri-uav workspace</maintainer>
  <license>BSD-3-Clause</license>

  <!-- Every module a Python file imports is declared here (test/test_package_dependencies.py checks it). -->
  <buildtool_depend>catkin</buildtool_depend>
  <buildtool_depend>python3-setuptools</buildtool_depend>
  <buildtool_depend>python3-catkin-pkg</buildtool_depend>
  <depend>rospy</depend>
  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <test_depend>python3-pytest</test_depend>
</package>
