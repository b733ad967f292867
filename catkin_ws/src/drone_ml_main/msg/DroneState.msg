# UAV state composed by Commander.updateStateAct() (thesis figure 2.16).
# Everything is in the local frame (map, ENU) except GLOBAL_position.
geometry_msgs/Vector3 position
geometry_msgs/Quaternion attitude
geometry_msgs/Vector3 attitude_eul
geometry_msgs/Vector3 linear_vel
geometry_msgs/Vector3 angular_vel
std_msgs/Float64 rel_alt
geographic_msgs/GeoPoint GLOBAL_position
