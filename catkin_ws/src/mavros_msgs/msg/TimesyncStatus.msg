# Time offset between the onboard and remote clocks.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

std_msgs/Header header
uint64 remote_timestamp_ns
int64 observed_offset_ns
int64 estimated_offset_ns
float32 round_trip_time_ms
