<?xml version="1.0"?>
<!-- The GPS-only baseline (thesis 1.1.1, 1.1.3): the surveyed cube positions flown as an AUTO.MISSION, no camera.
     Same arguments as mission.launch (sigma and policy are accepted and unused). -->
<launch>
  <!-- The nodes listen on loopback only unless the shell sets ROS_IP (or ROS_HOSTNAME, which wins over it):
       docs/ros-interface.md, "Running on a network". -->
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>
  <arg name="scenario" default="vineyard_row" doc="vineyard_row | scattered"/>
  <arg name="seed" default="10000" doc="world seed: 10000 and up are the evaluation worlds (uav_common.seeds)"/>
  <arg name="appearance" default="default" doc="default | low_sun | overcast | dry_season | camera"/>
  <arg name="mavlink" default="true" doc="the simulator's MAVLink links (false: none, e.g. missions run side by side)"/>
  <arg name="sigma" default="0.0" doc="accepted as mission.launch takes it, unused (no camera)"/>
  <arg name="gps_noise" default="0.0" doc="m, GPS noise the FCU believes"/>
  <arg name="out" default="/tmp/waypoint_mission"
       doc="folder (must exist) of summary.json and mission.bag"/>
  <!-- rosbag record stops recording (and keeps running) when less than this is free, 1G unless told: make mission
       refuses to start on less than its margin (tools/mission.py, min-free-mb) and passes at most that here -->
  <arg name="bag_min_space" default="32M" doc="rosbag record --min-space: free space (G, M, K) under which it stops"/>
  <arg name="record" default="true" doc="record OUT/mission.bag"/>
  <!-- the parameter catalogue and the mission-wide values in the mission's namespace (drone_ml_main.protocol
       MISSION_NS), relative: /mission/...; the nodes read ~name, then mission/name
       (docs/mission.md, "Where the parameters live") -->
  <rosparam command="load" file="$(find drone_ml_main)/config/Iris_param.yaml" ns="mission"/>
  <include file="$(find uav_sim_bridge)/launch/mavros_posix_sitl_CUSTOM.launch">
    <arg name="rtf" value="0"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="appearance" value="$(arg appearance)"/>
    <arg name="mavlink" value="$(arg mavlink)"/>
    <arg name="cameras" value="false"/>
    <arg name="gps_noise_sigma" value="$(arg gps_noise)"/>
    <arg name="output" value="log"/>
  </include>
  <node pkg="drone_ml_main" type="waypoint_mission.py" name="waypoint_mission" output="screen" required="true">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="out" value="$(arg out)"/>
    <param name="gps_noise_sigma" value="$(arg gps_noise)"/>
  </node>
  <!-- required: a mission without its bag would lose its record (OUT must exist: make mission creates it) -->
  <node if="$(arg record)" pkg="rosbag" type="record" name="mission_bag" output="log" required="true"
        args="--min-space=$(arg bag_min_space) -O $(arg out)/mission.bag /mavros/local_position/pose /mavros/setpoint_raw/local /mavros/state
              /uav_sim_bridge/ground_truth/odom /gazebo/model_states /mavros/mission/reached /tf /tf_static"/>
</launch>
