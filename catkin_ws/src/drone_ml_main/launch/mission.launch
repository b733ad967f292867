<?xml version="1.0"?>
<!-- One mission of the thesis, headless: simulator (lockstep: reproducible), control node, policy node and a
     rosbag of the run. Ends when the policy node has written OUT/summary.json. -->
<launch>
  <!-- The nodes listen on loopback only unless the shell sets ROS_IP (or ROS_HOSTNAME, which wins over it):
       docs/ros-interface.md, "Running on a network". -->
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>
  <arg name="scenario" default="vineyard_row" doc="vineyard_row | scattered"/>
  <arg name="seed" default="10000" doc="world seed: 10000 and up are the evaluation worlds (uav_common.seeds)"/>
  <arg name="appearance" default="default" doc="default | low_sun | overcast | dry_season | camera"/>
  <arg name="renderer" default="fast"
       doc="the cameras' renderer: fast (compiled, bit-identical to TinyRenderer, ~4x faster) | pybullet (TinyRenderer)"/>
  <arg name="thesis_mode" default="false" doc="the thesis's algorithms exactly: every switch of drone_ml_main.thesis_mode off"/>
  <arg name="switches" default="{}" doc="single switches on top, e.g. {row_max_gaps: 0} (drone_ml_main.thesis_mode)"/>
  <arg name="mavlink" default="true" doc="the simulator's MAVLink links (false: none, e.g. missions run side by side)"/>
  <arg name="policy" default="nearest" doc="nearest | optimal | rl | dqn_thesis | dqn_thesis_ros"/>
  <arg name="unet" default="small"
       doc="the control node's U-Net: small (default, at most 32 feature maps) | thesis64 (the thesis's 64) | a file"/>
  <arg name="unet_runtime" default="onnxruntime"
       doc="where the U-Net runs: onnxruntime (FP32, one thread, faster) | torch (the reference); segmentation.runtimes"/>
  <arg name="sigma" default="0.0" doc="m, position noise on the DroneState x, y (thesis 6.2.1)"/>
  <arg name="gps_noise" default="0.0" doc="m, GPS noise the FCU itself believes"/>
  <arg name="episodes" default="1" doc="episodes the policy node flies (its ~episodes)"/>
  <arg name="out" default="/tmp/mission"
       doc="folder (must exist) of summary.json, legs.jsonl and mission.bag"/>
  <arg name="record" default="true" doc="record OUT/mission.bag"/>
  <!-- rosbag record stops recording (and keeps running) when less than this is free, 1G unless told: make mission
       refuses to start on less than its margin (tools/mission.py, min-free-mb) and passes at most that here -->
  <arg name="bag_min_space" default="32M" doc="rosbag record --min-space: free space (G, M, K) under which it stops"/>
  <arg name="record_images" default="false"
       doc="the bag also holds the frontal rgb image, the U-Net mask (prediction_img) and contour_img"/>
  <arg name="rtf" default="0" doc="the simulator's real-time factor target; 0 = as fast as possible"/>
  <arg name="lockstep" default="true"
       doc="the simulator holds at each camera frame until the control node answers (reproducible missions)"/>
  <!-- pipelined lockstep: each frame's answer applies at the next gated frame, so the simulator's step and render
       overlap the control node's work (docs/evaluation.md, "Where a mission's time goes"); the summary says
       which ran -->
  <arg name="lockstep_pipeline" default="false"
       doc="pipelined lockstep: each frame's answer applies at the next gated frame (faster)"/>
  <!-- Hz (sim) of /clock: the mission's nodes stamp with frame times and time nothing finer than 0.1 s, and each
       /clock costs the simulator one write per subscriber
       (docs/CHANGELOG.md, "A mission's frame, measured and trimmed") -->
  <arg name="clock_rate" default="20" doc="Hz (sim time) of /clock"/>
  <!-- Hz (sim) of pose, velocity, imu, odometry, which also go out at every camera frame: the mission's nodes read
       the pose of each frame only, and every telemetry round costs the simulator one write per topic and subscriber
       (docs/CHANGELOG.md, "A mission's frame, measured and trimmed"); 10 sends them at the frames alone -->
  <arg name="telemetry_rate" default="10"
       doc="Hz (sim time) of pose, velocity, imu, odometry, also sent at every camera frame"/>
  <!-- e.g. a sampling profiler: docs/CHANGELOG.md, "A mission's frame, measured and trimmed" -->
  <arg name="sim_prefix" default="" doc="a command in front of the simulator node"/>
  <arg name="control_prefix" default="" doc="a command in front of the control node, e.g. a profiler"/>
  <arg name="ns" default=""
       doc="a namespace for the whole mission (nodes, topics, the parameter catalogue): ns:=m1 gives /m1/mavros/...;
            /clock and /gazebo/* stay global, as with Gazebo, so one master holds one mission"/>

  <!-- the namespace as a full name: the group's, and the prefix of the recorder's topics (rosbag would subscribe to
       a relative name in its namespace but store it relative in the bag) -->
  <arg name="topic_ns" doc="internal: ns as a full name, /NS/ (or /)"
       value="$(eval '/' + arg('ns').strip('/') + '/' if arg('ns').strip('/') else '/')"/>
  <group ns="$(arg topic_ns)">
  <!-- the parameter catalogue and the mission-wide values in the mission's namespace (drone_ml_main.protocol
       MISSION_NS), relative: /mission/..., with ns:=m1 /m1/mission/...; the nodes read ~name, then mission/name
       (docs/mission.md, "Where the parameters live") -->
  <group ns="mission">
    <rosparam command="load" file="$(find drone_ml_main)/config/Iris_param.yaml"/>
    <param name="thesis_mode" value="$(arg thesis_mode)"/>
    <rosparam param="switches" subst_value="true">$(arg switches)</rosparam>
    <param name="position_noise_sigma" value="$(arg sigma)"/>
    <param name="noise_seed" value="$(arg seed)"/>
  </group>

  <include file="$(find uav_sim_bridge)/launch/mavros_posix_sitl_CUSTOM.launch">
    <arg name="rtf" value="$(arg rtf)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="appearance" value="$(arg appearance)"/>
    <arg name="renderer" value="$(arg renderer)"/>
    <arg name="mavlink" value="$(arg mavlink)"/>
    <arg name="lockstep" value="$(arg lockstep)"/>
    <arg name="lockstep_cameras" value="depth_camera_frontal,depth_camera_downward"/>
    <arg name="lockstep_timeout" value="20.0"/>  <!-- > actuate_RL_choice ~action_wait (15 s) -->
    <arg name="lockstep_pipeline" value="$(arg lockstep_pipeline)"/>
    <arg name="start_paused" value="true"/>  <!-- actuate_RL_choice unpauses: a reproducible start -->
    <arg name="gps_noise_sigma" value="$(arg gps_noise)"/>
    <arg name="clock_rate" value="$(arg clock_rate)"/>
    <arg name="telemetry_rate" value="$(arg telemetry_rate)"/>
    <arg name="launch_prefix" value="$(arg sim_prefix)"/>
    <arg name="output" value="log"/>
  </include>
  <!-- rviz's scene: robot_description (the Iris) and the terrain and trees (/scene_markers/scene); the cubes are
       mission_markers' (results/rviz_capture.py starts it), so the scene leaves them out -->
  <include file="$(find uav_sim_bridge)/launch/rviz.launch">
    <arg name="seed" value="$(arg seed)"/>
    <arg name="appearance" value="$(arg appearance)"/>
    <arg name="cubes" value="false"/>
    <arg name="rviz" value="false"/>
  </include>

  <node pkg="drone_ml_main" type="actuate_RL_choice.py" name="actuate_RL_choice" output="log" required="true"
        launch-prefix="$(arg control_prefix)">
    <param name="unpause" value="true"/>
    <param name="action_wait" value="15.0"/>  <!-- s wall: a policy answers in ms; a hung one costs this once -->
    <param name="scenario" value="$(arg scenario)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="legs_log" value="$(arg out)/legs.jsonl"/>
    <param name="model" value="$(arg unet)"/>
    <param name="unet_runtime" value="$(arg unet_runtime)"/>
    <!-- the bag holds the run from its first frame (the physics starts once the recorder is connected) -->
    <param if="$(arg record)" name="wait_for_subscribers" value="mission_bag"/>
  </node>
  <node pkg="drone_ml_main" type="iris_follow_targets.py" name="iris_follow_targets" output="screen"
        required="true">
    <param name="policy" value="$(arg policy)"/>
    <param name="episodes" value="$(arg episodes)"/>
    <param name="out" value="$(arg out)"/>
    <param name="scenario" value="$(arg scenario)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="noise_sigma" value="$(arg sigma)"/>
    <param name="appearance" value="$(arg appearance)"/>
    <param name="gps_noise_sigma" value="$(arg gps_noise)"/>
    <param name="unet" value="$(arg unet)"/>
    <param name="unet_runtime" value="$(arg unet_runtime)"/>
  </node>
  <!-- the control node publishes prediction_img and contour_img only while someone listens: this recorder -->
  <arg name="image_topics"
       doc="internal: the image topics the bag records, none unless record_images"
       value="$(eval (arg('topic_ns') + 'depth_camera_frontal/rgb/image_raw ' + arg('topic_ns')
                                   + 'prediction_img ' + arg('topic_ns') + 'contour_img') if arg('record_images')
                                   else '')"/>
  <!-- required: a mission without its bag would lose its record (OUT must exist: make mission creates it). /tf,
       /tf_static and the frontal camera_info (the control node renders that camera anyway) let `rosbag play` + rviz
       show the flight's frames -->
  <node if="$(arg record)" pkg="rosbag" type="record" name="mission_bag" output="log" required="true"
        args="--min-space=$(arg bag_min_space) -O $(arg out)/mission.bag $(arg topic_ns)mavros/local_position/pose
              $(arg topic_ns)mavros/setpoint_raw/local $(arg topic_ns)mavros/state
              $(arg topic_ns)uav_sim_bridge/ground_truth/odom /gazebo/model_states
              $(arg topic_ns)actuate_RL_choice/debug $(arg topic_ns)RL_episode_status $(arg topic_ns)RL_choice
              $(arg topic_ns)BGRcam_state_env_topic /tf /tf_static $(arg topic_ns)depth_camera_frontal/rgb/camera_info
              $(arg image_topics)"/>
  </group>
</launch>
