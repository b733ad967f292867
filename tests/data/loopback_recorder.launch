<?xml version="1.0"?>
<!-- The smallest launch with each kind of process a mission has, for tests/test_launch_loopback.py: the master and
     rosout (roslaunch starts both), a rospy node of ours (mission_markers: light, no simulator) and a roscpp
     recorder (rosbag record) subscribed to it and to rosout, so TCPROS connections are up too. -->
<launch>
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>
  <arg name="out" doc="folder of the bag"/>
  <node pkg="drone_ml_main" type="mission_markers.py" name="loopback_probe_markers" output="log"/>
  <node pkg="rosbag" type="record" name="loopback_probe_bag" output="log"
        args="-O $(arg out)/probe.bag /mission_path /rosout_agg"/>
</launch>
