<?xml version="1.0"?>
<package format="3">
  <name>uav_sim_bridge</name>
  <version>0.1.0</version>
  <description>
    PyBullet simulator that stands in for Gazebo + PX4 SITL + mavros: an Iris quadrotor with a PX4-like flight
    controller, the thesis's terrain, trees and target cubes, two depth cameras, mavros- and Gazebo-named ROS
    interfaces and a MAVLink endpoint.
  </description>
  <maintainer email="dev@agri-uav.invalid">agri-uav workspace</maintainer>
  <license>BSD-3-Clause</license>

  <!-- Every module a Python file imports is declared here (uav_common's test_package_dependencies.py checks it).
       Python keys are rosdep's (ros/rosdistro rosdep/python.yaml); *-pip keys install from PyPI. The versions the
       project pins are in the workspace's requirements.txt. -->
  <buildtool_depend>catkin</buildtool_depend>
  <buildtool_depend>python3-setuptools</buildtool_depend>
  <buildtool_depend>python3-catkin-pkg</buildtool_depend>
  <depend>rospy</depend>
  <depend>uav_common</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>geographic_msgs</depend>
  <depend>mavros_msgs</depend>
  <depend>gazebo_msgs</depend>
  <depend>visualization_msgs</depend>
  <exec_depend>tf2_ros</exec_depend>
  <!-- launch/rviz.launch starts rviz (rviz:=true) with the Iris model (urdf/iris.urdf) and the scene markers -->
  <exec_depend>rviz</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <exec_depend>python3-pymavlink-pip</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>rosgraph</test_depend>
  <test_depend>tf2_msgs</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- No rosdep key exists for MAVSDK-Python (a real MAVLink client in mavsdk.test): the *-pip naming is kept
       for when one is added; until then `rosdep install` needs skip-keys="python3-mavsdk-pip" and pip installs it
       from requirements.txt. -->
  <test_depend>python3-mavsdk-pip</test_depend>
</package>
