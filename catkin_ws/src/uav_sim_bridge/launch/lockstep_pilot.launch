<?xml version="1.0"?>
<!-- Lockstep check: the bridge (paused, lockstep, as fast as possible) and a scripted pilot answering every
     frontal frame; ends when the pilot has written its trajectory. -->
<launch>
  <!-- The nodes listen on loopback only unless the shell sets ROS_IP (or ROS_HOSTNAME, which wins over it):
       docs/ros-interface.md, "Running on a network". -->
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>
  <arg name="out" doc="JSON file of the pilot's trajectory (required)"/>
  <arg name="seed" default="0" doc="terrain / trees / targets seed"/>
  <arg name="duration" default="12.0" doc="s (sim time) the pilot flies before writing its trajectory"/>
  <arg name="lockstep_pipeline" default="false" doc="each answer applied at the next frontal frame"/>
  <arg name="start_delay" default="0.0" doc="s wall the pilot waits before unpausing (a recorder beside it connects)"/>
  <include file="$(find uav_sim_bridge)/launch/mavros_posix_sitl_CUSTOM.launch">
    <arg name="rtf" value="0"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="lockstep" value="true"/>
    <arg name="lockstep_timeout" value="5.0"/>
    <arg name="lockstep_pipeline" value="$(arg lockstep_pipeline)"/>
    <arg name="start_paused" value="true"/>
    <arg name="output" value="log"/>
  </include>
  <node pkg="uav_sim_bridge" type="lockstep_pilot.py" name="lockstep_pilot" output="log" required="true">
    <param name="out" value="$(arg out)"/>
    <param name="duration" value="$(arg duration)"/>
    <param name="start_delay" value="$(arg start_delay)"/>
  </node>
</launch>
