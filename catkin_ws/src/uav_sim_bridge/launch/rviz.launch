<?xml version="1.0"?>
<!-- rviz's view of the simulated scene: the Iris model (robot_description, urdf/iris.urdf, moved by the bridge's tf
     map -> base_link), the terrain, trees and target cubes (scene_markers: /scene_markers/scene), and rviz itself
     unless rviz:=false. Start it beside mavros_posix_sitl_CUSTOM.launch with the same seed, appearance, shadows,
     x and y, or include it from a parent launch file (drone_ml_main's mission.launch does, rviz:=false).
     docs/ros-interface.md, "rviz: the drone and the scene"; the markers are in map, the FCU's local frame. -->
<launch>
  <!-- The nodes listen on loopback only unless the shell sets ROS_IP (or ROS_HOSTNAME, which wins over it):
       docs/ros-interface.md, "Running on a network". -->
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>
  <arg name="seed" default="0" doc="the simulator's world seed (terrain and trees)"/>
  <arg name="appearance" default="default" doc="the simulator's appearance preset (the terrain's colours)"/>
  <arg name="shadows" default="true" doc="the simulator's shadows (tree shadows in the terrain's colours)"/>
  <arg name="x" default="0" doc="the vehicle's spawn x in the world, m (the markers are shifted into map)"/>
  <arg name="y" default="0" doc="the vehicle's spawn y in the world, m"/>
  <arg name="frame_id" default="map" doc="frame of the scene markers (world with several vehicles; then x = y = 0)"/>
  <arg name="resolution" default="0" doc="m, terrain mesh vertex spacing; 0 = the simulator's heightfield (2 m)"/>
  <arg name="trees" default="true" doc="draw the trees"/>
  <arg name="cubes" default="true" doc="draw the target cubes from /gazebo/model_states"/>
  <arg name="rviz" default="true" doc="start rviz (false: only robot_description and the scene markers)"/>
  <arg name="rviz_config" default="$(find uav_sim_bridge)/config/scene.rviz" doc="rviz config file"/>

  <param name="robot_description" textfile="$(find uav_sim_bridge)/urdf/iris.urdf"/>
  <node pkg="uav_sim_bridge" type="scene_markers.py" name="scene_markers" output="log">
    <param name="seed" value="$(arg seed)"/>
    <param name="appearance" value="$(arg appearance)"/>
    <param name="shadows" value="$(arg shadows)"/>
    <param name="x" value="$(arg x)"/>
    <param name="y" value="$(arg y)"/>
    <param name="frame_id" type="str" value="$(arg frame_id)"/>
    <param name="resolution" value="$(arg resolution)"/>
    <param name="trees" value="$(arg trees)"/>
    <param name="cubes" value="$(arg cubes)"/>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(arg rviz_config)" output="log"/>
</launch>
