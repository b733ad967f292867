# An opaque payload tunnelled through MAVLink.
# Wire-compatible with upstream mavros_msgs (mavros 1.x master); field names, types, order and constants as there.

uint8 target_system
uint8 target_component
uint16 payload_type
uint8 payload_length
uint8[128] payload

uint16 PAYLOAD_TYPE_UNKNOWN = 0
uint16 PAYLOAD_TYPE_STORM32_RESERVED0 = 200
uint16 PAYLOAD_TYPE_STORM32_RESERVED1 = 201
uint16 PAYLOAD_TYPE_STORM32_RESERVED2 = 202
uint16 PAYLOAD_TYPE_STORM32_RESERVED3 = 203
uint16 PAYLOAD_TYPE_STORM32_RESERVED4 = 204
uint16 PAYLOAD_TYPE_STORM32_RESERVED5 = 205
uint16 PAYLOAD_TYPE_STORM32_RESERVED6 = 206
uint16 PAYLOAD_TYPE_STORM32_RESERVED7 = 207
uint16 PAYLOAD_TYPE_STORM32_RESERVED8 = 208
uint16 PAYLOAD_TYPE_STORM32_RESERVED9 = 209
