<?xml version="1.0"?>
<!-- Workspace-level entry point: `roslaunch launch/simulation.launch` from the repository root.
     The simulator with the commander node logging the DroneState; extra args pass through to the bridge. -->
<launch>
  <!-- The nodes listen on loopback only unless the shell sets ROS_IP (or ROS_HOSTNAME, which wins over it):
       docs/ros-interface.md, "Running on a network". -->
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>
  <arg name="rtf" default="1.0" doc="real-time factor target; 0 = as fast as possible"/>
  <arg name="seed" default="0" doc="terrain / trees / targets seed"/>
  <arg name="scenario" default="vineyard_row" doc="vineyard_row | scattered"/>
  <arg name="gui" default="false" doc="PyBullet GUI window (needs a display)"/>
  <include file="$(find uav_sim_bridge)/launch/mavros_posix_sitl_CUSTOM.launch">
    <arg name="rtf" value="$(arg rtf)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="gui" value="$(arg gui)"/>
  </include>
  <rosparam command="load" ns="mission" file="$(find drone_ml_main)/config/Iris_param.yaml"/>
  <node pkg="drone_ml_main" type="commander.py" name="commander" output="screen"/>
</launch>
