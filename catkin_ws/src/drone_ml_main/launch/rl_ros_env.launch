<?xml version="1.0"?>
<!-- The ROS side of the RL environment (thesis 5.2.3): simulator (lockstep) + control node with targ_LOC
     pre-initialised after each reset (thesis 6.3.1). start_RL_learning.py / `make eval-rl ENV=ros` talk to it. -->
<launch>
  <arg name="scenario" default="scattered"/>
  <arg name="seed" default="0"/>
  <rosparam command="load" file="$(find drone_ml_main)/config/Iris_param.yaml"/>
  <include file="$(find uav_sim_bridge)/launch/mavros_posix_sitl_CUSTOM.launch">
    <arg name="rtf" value="0"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="lockstep" value="true"/>
    <arg name="lockstep_cameras" value="depth_camera_frontal,depth_camera_downward"/>
    <arg name="lockstep_timeout" value="40.0"/>  <!-- > actuate_RL_choice ~action_wait (30 s) -->
    <arg name="start_paused" value="true"/>  <!-- actuate_RL_choice unpauses: a reproducible start -->
    <arg name="output" value="log"/>
  </include>
  <node pkg="drone_ml_main" type="actuate_RL_choice.py" name="actuate_RL_choice" output="log" required="true">
    <param name="unpause" value="true"/>
    <param name="scenario" value="$(arg scenario)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="preinit_targets" value="true"/>
  </node>
</launch>
