# A tune for the autopilot's buzzer.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

uint8 QBASIC1_1 = 1
uint8 MML_MODERN = 2

uint8 format
string tune
