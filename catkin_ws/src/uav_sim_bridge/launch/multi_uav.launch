<?xml version="1.0"?>
<!-- Several Iris in one world, as PX4's multi_uav_mavros_sitl.launch: vehicle i has the namespace uav<i>
     (/uav1/mavros/state, /uav1/depth_camera_frontal/...), the Gazebo model iris_<i>, the frames uav<i>/map and
     uav<i>/base_link under world, and MAVLink instance i (ports offset by i as PX4 SITL's -i, system id i+1).
     docs/ros-interface.md, "Two vehicles". -->
<launch>
  <!-- The nodes listen on loopback only unless the shell sets ROS_IP (or ROS_HOSTNAME, which wins over it):
       docs/ros-interface.md, "Running on a network". -->
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>
  <arg name="n" default="2" doc="number of vehicles"/>
  <arg name="x" default="0" doc="uav0's spawn x, m (uav i spawns spacing * i further along y)"/>
  <arg name="y" default="0" doc="uav0's spawn y, m"/>
  <arg name="spacing" default="3.0" doc="m along y between consecutive vehicles (PX4's sitl_multiple_run.sh)"/>
  <arg name="rtf" default="1.0" doc="real-time factor target; 0 = as fast as possible"/>
  <arg name="seed" default="10000" doc="terrain / trees / targets seed"/>
  <arg name="scenario" default="vineyard_row" doc="vineyard_row | scattered"/>
  <arg name="lockstep" default="false" doc="hold at each frontal frame until each vehicle's controller answers"/>
  <arg name="cameras" default="true" doc="render each vehicle's frontal and downward cameras"/>
  <arg name="mavlink" default="true" doc="a MAVLink endpoint per vehicle (instance i)"/>
  <arg name="paused" default="false" doc="start with physics paused"/>
  <arg name="fcu_params" default="{}" doc="PX4 parameter overrides for every vehicle, as a YAML dict"/>
  <arg name="rviz" default="false" doc="rviz with the scene in the world frame (launch/rviz.launch)"/>
  <arg name="output" default="screen" doc="the simulator node's output: screen | log"/>
  <include file="$(find uav_sim_bridge)/launch/mavros_posix_sitl_CUSTOM.launch">
    <arg name="vehicles" value="$(arg n)"/>
    <arg name="x" value="$(arg x)"/>
    <arg name="y" value="$(arg y)"/>
    <arg name="spacing" value="$(arg spacing)"/>
    <arg name="rtf" value="$(arg rtf)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="lockstep" value="$(arg lockstep)"/>
    <arg name="cameras" value="$(arg cameras)"/>
    <arg name="mavlink" value="$(arg mavlink)"/>
    <arg name="paused" value="$(arg paused)"/>
    <arg name="fcu_params" value="$(arg fcu_params)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="output" value="$(arg output)"/>
  </include>
</launch>
