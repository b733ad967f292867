cmake_minimum_required(VERSION 3.0.2)
project(mavros_msgs)

find_package(catkin REQUIRED COMPONENTS message_generation std_msgs geometry_msgs geographic_msgs)

add_message_files(DIRECTORY msg FILES
  Altitude.msg
  AttitudeTarget.msg
  ExtendedState.msg
  HomePosition.msg
  ParamValue.msg
  PositionTarget.msg
  State.msg
  Waypoint.msg
  WaypointList.msg
  WaypointReached.msg
)
add_service_files(DIRECTORY srv FILES
  CommandBool.srv
  CommandLong.srv
  CommandTOL.srv
  ParamGet.srv
  ParamSet.srv
  SetMode.srv
  StreamRate.srv
  WaypointClear.srv
  WaypointPull.srv
  WaypointPush.srv
  WaypointSetCurrent.srv
)

generate_messages(DEPENDENCIES std_msgs geometry_msgs geographic_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs geometry_msgs geographic_msgs)
