<?xml version="1.0"?>
<package format="2">
  <name>gazebo_msgs</name>
  <version>1.0.0</version>
  <description>Every message and service of gazebo_msgs (gazebo_ros_pkgs noetic-devel), wire-compatible with upstream (identical MD5 sums). Steps aside when the real gazebo_msgs is installed or in the workspace.</description>
  <maintainer email="dev@agri-uav.invalid">agri-uav workspace</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>trajectory_msgs</depend>
  <export>
    <architecture_independent/>
  </export>
</package>
