# Time stamp of a camera frame synchronised with the IMU.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

time frame_stamp
int32 frame_seq_id
