<?xml version="1.0"?>
<!-- The ROS side of the RL environment (thesis 5.2.3): simulator (lockstep) + control node with targ_LOC
     pre-initialised after each reset (thesis 6.3.1). start_RL_learning.py / `make eval-rl ENV=ros` talk to it. -->
<launch>
  <!-- The nodes listen on loopback only unless the shell sets ROS_IP (or ROS_HOSTNAME, which wins over it):
       docs/ros-interface.md, "Running on a network". -->
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>
  <arg name="scenario" default="scattered" doc="vineyard_row | scattered"/>
  <arg name="seed" default="10000" doc="world seed: 10000 and up are the evaluation worlds (uav_common.seeds)"/>
  <arg name="appearance" default="default" doc="default | low_sun | overcast | dry_season | camera"/>
  <arg name="thesis_mode" default="false" doc="the thesis's algorithms exactly: every switch of drone_ml_main.thesis_mode off"/>
  <arg name="switches" default="{}" doc="single switches on top, e.g. {row_max_gaps: 0} (drone_ml_main.thesis_mode)"/>
  <arg name="mavlink" default="true" doc="the simulator's MAVLink links (false: none, e.g. simulators side by side)"/>
  <arg name="unet" default="small" doc="the control node's U-Net: small | thesis64 | a file (mission.launch)"/>
  <arg name="lockstep_pipeline" default="false"
       doc="pipelined lockstep: each setpoint applied one gated frame late, faster (mission.launch)"/>
  <!-- the parameter catalogue and the mission-wide values in the mission's namespace (drone_ml_main.protocol
       MISSION_NS), relative: /mission/...; the nodes read ~name, then mission/name
       (docs/mission.md, "Where the parameters live") -->
  <group ns="mission">
    <rosparam command="load" file="$(find drone_ml_main)/config/Iris_param.yaml"/>
    <param name="thesis_mode" value="$(arg thesis_mode)"/>
    <rosparam param="switches" subst_value="true">$(arg switches)</rosparam>
  </group>
  <include file="$(find uav_sim_bridge)/launch/mavros_posix_sitl_CUSTOM.launch">
    <arg name="rtf" value="0"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="appearance" value="$(arg appearance)"/>
    <arg name="lockstep" value="true"/>
    <arg name="lockstep_cameras" value="depth_camera_frontal,depth_camera_downward"/>
    <arg name="lockstep_timeout" value="40.0"/>  <!-- > actuate_RL_choice ~action_wait (30 s) -->
    <arg name="lockstep_pipeline" value="$(arg lockstep_pipeline)"/>
    <!-- as mission.launch: the control node reads each frame's pose, sent with the frame, and times nothing finer
         than a frame; fewer writes per simulated second
         (docs/CHANGELOG.md, "A mission's frame, measured and trimmed") -->
    <arg name="clock_rate" value="20"/>
    <arg name="telemetry_rate" value="10"/>
    <arg name="start_paused" value="true"/>  <!-- actuate_RL_choice unpauses: a reproducible start -->
    <arg name="output" value="log"/>
    <arg name="mavlink" value="$(arg mavlink)"/>
  </include>
  <node pkg="drone_ml_main" type="actuate_RL_choice.py" name="actuate_RL_choice" output="log" required="true">
    <param name="unpause" value="true"/>
    <param name="scenario" value="$(arg scenario)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="preinit_targets" value="true"/>
    <param name="model" value="$(arg unet)"/>
  </node>
</launch>
