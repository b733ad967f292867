# Altitudes (MAVLink ALTITUDE), metres.
std_msgs/Header header
float32 monotonic
float32 amsl
float32 local
float32 relative
float32 terrain
float32 bottom_clearance
