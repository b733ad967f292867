<?xml version="1.0"?>
<package format="2">
  <name>drone_ml_main</name>
  <version>0.1.0</version>
  <description>
    The thesis package: Commander (mavros client), DroneState, key controls, U-Net target segmentation,
    target allocation (buffer_matrix / targ_LOC), PID guidance and the target-order policies.
  </description>
  <maintainer email="dev@agri-uav.invalid">agri-uav workspace</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <depend>rospy</depend>
  <depend>uav_common</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geographic_msgs</depend>
  <depend>mavros_msgs</depend>
  <depend>gazebo_msgs</depend>
  <exec_depend>uav_sim_bridge</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <test_depend>rostest</test_depend>
</package>
