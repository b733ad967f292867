# Real-time factor and sensor update rates of the simulator.
# Wire-compatible with upstream gazebo_msgs (gazebo_ros_pkgs noetic-devel); field names, types, order and constants as there.

Header header

float64 real_time_factor
gazebo_msgs/SensorPerformanceMetric[] sensors
