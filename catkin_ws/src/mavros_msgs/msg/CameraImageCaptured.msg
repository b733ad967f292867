# Position and orientation where a camera took a picture.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

std_msgs/Header header

geometry_msgs/Quaternion orientation
geographic_msgs/GeoPoint geo
float32 relative_alt
int32 image_index
int8 capture_result
string file_url
