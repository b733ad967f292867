<?xml version="1.0"?>
<package format="2">
  <name>mavros_msgs</name>
  <version>0.1.0</version>
  <description>Interface-compatible subset of mavros_msgs (upstream field layouts) for the uav_sim_bridge simulator.</description>
  <maintainer email="dev@agri-uav.invalid">agri-uav workspace</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>geographic_msgs</depend>
</package>
