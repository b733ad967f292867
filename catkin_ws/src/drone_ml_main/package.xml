<?xml version="1.0"?>
<package format="3">
  <name>drone_ml_main</name>
  <version>0.1.0</version>
  <description>
    The thesis package: Commander (mavros client), DroneState, key controls, U-Net target segmentation,
    target allocation (buffer_matrix / targ_LOC), PID guidance and the target-order policies.
  </description>
  <maintainer email="dev@agri-uav.invalid">agri-uav workspace</maintainer>
  <license>BSD-3-Clause</license>

  <!-- Every module a Python file imports is declared here (uav_common's test_package_dependencies.py checks it).
       Python keys are rosdep's (ros/rosdistro rosdep/python.yaml); *-pip keys install from PyPI. The versions the
       project pins are in the workspace's requirements.txt (torch's, a CPU build, in tools/setup.sh). -->
  <buildtool_depend>catkin</buildtool_depend>
  <buildtool_depend>python3-setuptools</buildtool_depend>
  <buildtool_depend>python3-catkin-pkg</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <depend>rospy</depend>
  <depend>uav_common</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geographic_msgs</depend>
  <depend>mavros_msgs</depend>
  <depend>gazebo_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>message_filters</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <!-- launcher.py runs roslaunch and rostopic; rviz shows config/mission.rviz (results/rviz_capture.py, which
       also uses Xvfb, xdotool and ImageMagick's import for headless screenshots). -->
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rostopic</exec_depend>
  <exec_depend>rosgraph</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>xvfb</exec_depend>
  <exec_depend>xdotool</exec_depend>
  <exec_depend>imagemagick</exec_depend>
  <!-- The simulator: the launch files start it; only segmentation/dataset.py and evaluate.py import it. -->
  <exec_depend>uav_sim_bridge</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-tk</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-onnxruntime-pip</exec_depend>
  <exec_depend>python3-gymnasium-pip</exec_depend>
  <exec_depend>python3-stable-baselines3-pip</exec_depend>
  <exec_depend>python3-sb3-contrib-pip</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>genpy</test_depend>
  <test_depend>python3-pytest</test_depend>
</package>
