# Attitude command sent to a gimbal device.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

uint8 target_system
uint8 target_component

uint16 flags

uint16 FLAGS_RETRACT = 1
uint16 FLAGS_NEUTRAL = 2
uint16 FLAGS_ROLL_LOCK = 4
uint16 FLAGS_PITCH_LOCK = 8
uint16 FLAGS_YAW_LOCK = 16

geometry_msgs/Quaternion q
float32 angular_velocity_x
float32 angular_velocity_y
float32 angular_velocity_z
