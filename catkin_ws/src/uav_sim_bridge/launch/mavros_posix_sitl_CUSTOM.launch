<?xml version="1.0"?>
<!-- The thesis's mavros_posix_sitl_CUSTOM.launch: world + Iris + PX4-like FCU + mavros-named interfaces,
     all in one PyBullet node. roslaunch starts the master. -->
<launch>
  <!-- The nodes listen on loopback only unless the shell sets ROS_IP (or ROS_HOSTNAME, which wins over it):
       docs/ros-interface.md, "Running on a network". -->
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>
  <!-- PX4's mavros_posix_sitl.launch arguments: a parent launch file written for PX4 passes them unchanged.
       x y z R P Y (spawn pose), paused and gui are honoured; the others are accepted and have no effect here. -->
  <arg name="x" default="0" doc="spawn x in the world, m (the FCU's local origin is below the spawn point)"/>
  <arg name="y" default="0" doc="spawn y in the world, m"/>
  <arg name="z" default="0" doc="spawn height above the ground, m (0 = standing on it)"/>
  <arg name="R" default="0" doc="spawn roll, rad"/>
  <arg name="P" default="0" doc="spawn pitch, rad"/>
  <arg name="Y" default="0" doc="spawn yaw, rad (ENU: 0 = east)"/>
  <arg name="paused" default="false" doc="start with physics paused (as Gazebo's paused)"/>
  <arg name="est" default="ekf2" doc="accepted, no effect (the FCU believes the true state, plus gps_noise_sigma)"/>
  <arg name="vehicle" default="iris" doc="accepted, no effect (the vehicle is always the Iris)"/>
  <arg name="world" default="" doc="accepted, no effect (use seed and scenario)"/>
  <arg name="sdf" default="" doc="accepted, no effect"/>
  <arg name="debug" default="false" doc="accepted, no effect"/>
  <arg name="verbose" default="false" doc="accepted, no effect"/>
  <arg name="respawn_gazebo" default="false" doc="accepted, no effect"/>
  <arg name="fcu_url" default="udp://:14540@localhost:14557" doc="accepted, no effect (no separate mavros runs)"/>
  <arg name="respawn_mavros" default="false" doc="accepted, no effect"/>
  <arg name="interactive" default="true" doc="accepted, no effect (there is no PX4 shell)"/>
  <arg name="gui" default="false" doc="PyBullet GUI window (needs a display); PX4's default is true"/>
  <arg name="rtf" default="$(optenv PX4_SIM_SPEED_FACTOR 1.0)"
       doc="real-time factor target; 0 = as fast as possible (default: PX4_SIM_SPEED_FACTOR, as PX4 SITL takes it)"/>
  <arg name="seed" default="0" doc="terrain / trees / targets seed"/>
  <arg name="scenario" default="vineyard_row" doc="vineyard_row | scattered"/>
  <arg name="lockstep" default="false" doc="hold at each frontal frame until the controller answers"/>
  <arg name="lockstep_timeout" default="0.5" doc="s (wall) to wait for the controller at one frame"/>
  <arg name="lockstep_cameras" default="depth_camera_frontal" doc="cameras whose frames the controller answers"/>
  <arg name="lockstep_pipeline" default="false"
       doc="lockstep with one frame of setpoint latency: an answer applies at the next gated frame (faster)"/>
  <arg name="cameras" default="true" doc="render the frontal and downward depth cameras"/>
  <arg name="shadows" default="true" doc="shadows in the camera images"/>
  <arg name="appearance" default="default" doc="default | low_sun | overcast | dry_season | camera (light, season, camera)"/>
  <arg name="renderer" default="fast" doc="pybullet | fast (camera renderer: fast is a compiled TinyRenderer, the same pictures bit for bit, ~4x faster; falls back to pybullet, logged, when it cannot load)"/>
  <arg name="start_paused" default="$(arg paused)" doc="start with physics paused (same as paused)"/>
  <arg name="gps_noise_sigma" default="0.0" doc="m, horizontal GPS noise the FCU believes"/>
  <arg name="fcu_params" default="{}" doc="PX4 parameter overrides as a YAML dict"/>
  <arg name="clock_rate" default="100" doc="Hz (sim time) of /clock"/>
  <arg name="telemetry_rate" default="50" doc="Hz (sim time) of pose, velocity, imu, tf"/>
  <!-- MAVLink endpoint: PX4 SITL instance 0's UDP links on the same flight controller -->
  <arg name="mavlink" default="true" doc="speak MAVLink v2 over UDP like PX4 SITL (QGC, MAVProxy, MAVSDK)"/>
  <arg name="mavlink_bind" default="127.0.0.1" doc="address the MAVLink links bind (loopback unless changed)"/>
  <arg name="mavlink_port" default="18570" doc="GCS link local UDP port (0 = any free, -1 = no GCS link)"/>
  <arg name="mavlink_remote_port" default="14550" doc="port the GCS link streams to (QGC/MAVProxy udpin)"/>
  <arg name="mavlink_offboard_port" default="14580" doc="offboard/API link local UDP port (-1 = no such link)"/>
  <arg name="mavlink_offboard_remote_port" default="14540" doc="port the API link streams to (MAVSDK udp://:14540)"/>
  <arg name="mavlink_remote_host" default="127.0.0.1" doc="host both links stream to (they also answer senders)"/>
  <!-- Names, as PX4 SITL's multi-vehicle launch files set them (docs/ros-interface.md, "Two vehicles") -->
  <arg name="ns" default="" doc="namespace of the vehicle's topics (e.g. uav1: /uav1/mavros/state); /clock and /gazebo stay global"/>
  <arg name="mavros_ns" default="mavros" doc="mavros's namespace inside ns"/>
  <arg name="tf_prefix" default="" doc="frame names prefix: tf_prefix/map, tf_prefix/base_link, ... (empty = map, base_link)"/>
  <arg name="instance" default="0" doc="PX4 SITL instance (its -i): MAVLink ports offset by it, system id instance+1"/>
  <arg name="model_name" default="iris" doc="the vehicle's Gazebo model name"/>
  <arg name="vehicles" default="1" doc="vehicles in the world: uav0, uav1, ... (multi_uav.launch sets it)"/>
  <arg name="spacing" default="3.0" doc="m along y between the vehicles' spawn points (several vehicles)"/>
  <arg name="rviz" default="false" doc="rviz with the Iris, the terrain, trees and cubes (launch/rviz.launch)"/>
  <arg name="rviz_config" default="$(find uav_sim_bridge)/config/scene.rviz" doc="rviz config (rviz:=true)"/>
  <arg name="output" default="screen" doc="the simulator node's output: screen | log"/>
  <arg name="launch_prefix" default="" doc="e.g. a profiler command in front of the node"/>

  <param name="/use_sim_time" value="true"/>
  <node pkg="uav_sim_bridge" type="sim_node.py" name="uav_sim_bridge" output="$(arg output)" required="true"
        launch-prefix="$(arg launch_prefix)">
    <param name="ns" type="str" value="$(arg ns)"/>
    <param name="mavros_ns" type="str" value="$(arg mavros_ns)"/>
    <param name="tf_prefix" type="str" value="$(arg tf_prefix)"/>
    <param name="instance" value="$(arg instance)"/>
    <param name="model_name" type="str" value="$(arg model_name)"/>
    <param name="vehicles" value="$(arg vehicles)"/>
    <param name="spacing" value="$(arg spacing)"/>
    <param name="gui" value="$(arg gui)"/>
    <param name="rtf" value="$(arg rtf)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="scenario" value="$(arg scenario)"/>
    <param name="lockstep" value="$(arg lockstep)"/>
    <param name="lockstep_timeout" value="$(arg lockstep_timeout)"/>
    <param name="lockstep_cameras" value="$(arg lockstep_cameras)"/>
    <param name="lockstep_pipeline" value="$(arg lockstep_pipeline)"/>
    <param name="cameras" value="$(arg cameras)"/>
    <param name="shadows" value="$(arg shadows)"/>
    <param name="appearance" value="$(arg appearance)"/>
    <param name="renderer" value="$(arg renderer)"/>
    <param name="start_paused" value="$(arg start_paused)"/>
    <param name="gps_noise_sigma" value="$(arg gps_noise_sigma)"/>
    <param name="clock_rate" value="$(arg clock_rate)"/>
    <param name="telemetry_rate" value="$(arg telemetry_rate)"/>
    <param name="x" value="$(arg x)"/>
    <param name="y" value="$(arg y)"/>
    <param name="z" value="$(arg z)"/>
    <param name="R" value="$(arg R)"/>
    <param name="P" value="$(arg P)"/>
    <param name="Y" value="$(arg Y)"/>
    <param name="inert_launch_args" type="str" value="est=$(arg est) vehicle=$(arg vehicle) world=$(arg world) sdf=$(arg sdf) debug=$(arg debug) verbose=$(arg verbose) respawn_gazebo=$(arg respawn_gazebo) fcu_url=$(arg fcu_url) respawn_mavros=$(arg respawn_mavros) interactive=$(arg interactive)"/>
    <rosparam param="fcu_params" subst_value="true">$(arg fcu_params)</rosparam>
    <param name="mavlink" value="$(arg mavlink)"/>
    <param name="mavlink_bind" type="str" value="$(arg mavlink_bind)"/>
    <param name="mavlink_port" value="$(arg mavlink_port)"/>
    <param name="mavlink_remote_port" value="$(arg mavlink_remote_port)"/>
    <param name="mavlink_offboard_port" value="$(arg mavlink_offboard_port)"/>
    <param name="mavlink_offboard_remote_port" value="$(arg mavlink_offboard_remote_port)"/>
    <param name="mavlink_remote_host" type="str" value="$(arg mavlink_remote_host)"/>
  </node>
  <!-- rviz's scene: the Iris (robot_description), terrain, trees and cubes; with several vehicles in the world frame -->
  <include if="$(arg rviz)" file="$(find uav_sim_bridge)/launch/rviz.launch">
    <arg name="seed" value="$(arg seed)"/>
    <arg name="appearance" value="$(arg appearance)"/>
    <arg name="shadows" value="$(arg shadows)"/>
    <arg name="x" value="$(eval x if int(vehicles) == 1 else 0)"/>
    <arg name="y" value="$(eval y if int(vehicles) == 1 else 0)"/>
    <arg name="frame_id" value="$(eval ('%s/map' % tf_prefix.strip('/') if tf_prefix.strip('/') else 'map') if int(vehicles) == 1 else 'world')"/>
    <arg name="rviz_config" value="$(arg rviz_config)"/>
  </include>
</launch>
