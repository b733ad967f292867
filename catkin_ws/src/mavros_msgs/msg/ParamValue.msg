# A parameter value: integer or real field.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

int64 integer
float64 real
