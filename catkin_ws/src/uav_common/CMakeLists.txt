cmake_minimum_required(VERSION 3.0.2)
project(uav_common)

find_package(catkin REQUIRED COMPONENTS rospy std_msgs sensor_msgs)

catkin_python_setup()

# The extras give the workspace's packages uav_common_add_rostests().
catkin_package(CATKIN_DEPENDS rospy std_msgs sensor_msgs CFG_EXTRAS uav_common-extras.cmake)
