# RTK baseline of a GNSS receiver (MAVLink GPS_RTK).
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

std_msgs/Header header

uint8 rtk_receiver_id
int16 wn
uint32 tow
uint8 rtk_health
uint8 rtk_rate
uint8 nsats
int32 baseline_a
int32 baseline_b
int32 baseline_c
uint32 accuracy
int32 iar_num_hypotheses
