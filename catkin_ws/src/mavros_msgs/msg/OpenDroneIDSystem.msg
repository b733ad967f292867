# Open Drone ID: operator location and area.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

uint8 LOCATION_TYPE_TAKEOFF = 0
uint8 LOCATION_TYPE_LIVE_GNSS = 1
uint8 LOCATION_TYPE_FIXED = 2

uint8 CLASSIFICATION_TYPE_UNDECLARED = 0
uint8 CLASSIFICATION_TYPE_EU = 1

std_msgs/Header header
string id_or_mac
uint8 operator_location_type
uint8 classification_type
int32 operator_latitude
int32 operator_longitude
uint16 area_count
uint16 area_radius
float32 area_ceiling
float32 area_floor
uint8 category_eu
uint8 class_eu
float32 operator_altitude_geo
