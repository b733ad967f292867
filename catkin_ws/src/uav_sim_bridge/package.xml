<?xml version="1.0"?>
<package format="2">
  <name>uav_sim_bridge</name>
  <version>0.1.0</version>
  <description>
    PyBullet simulator that stands in for Gazebo + PX4 SITL + mavros: an Iris quadrotor with a PX4-like flight
    controller, the thesis's terrain, trees and target cubes, two depth cameras, mavros- and Gazebo-named ROS
    interfaces and a MAVLink endpoint.
  </description>
  <maintainer email="dev@agri-uav.invalid">agri-uav workspace</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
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
  <exec_depend>tf2_ros</exec_depend>
  <test_depend>rostest</test_depend>
</package>
