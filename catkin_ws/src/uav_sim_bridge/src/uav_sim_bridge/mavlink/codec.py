"""MAVLink's wire side of the simulated PX4: identity, capabilities, constants and pure conversions.

PARAM_VALUE encoding (PX4's bytewise ints), MISSION_ITEM(_INT) coordinates, SET_POSITION_TARGET_LOCAL_NED in NED/FRD
to the FCU's ENU/FLU setpoints. No sockets, no simulator: unit-tested directly.
"""
from __future__ import annotations

import math
import struct
from typing import Sequence, Tuple

from pymavlink.dialects.v20 import common as mavlink2

from uav_common import frames
from ..fcu import mission
from ..fcu.setpoints import (IGNORE_AFX, IGNORE_AFY, IGNORE_PX, IGNORE_PY, IGNORE_VX, IGNORE_VY, Setpoint,
                             setpoint_from_position_target)


M = mavlink2
Addr = Tuple[str, int]

SYSTEM_ID = 1
COMPONENT_ID = 1  # MAV_COMP_ID_AUTOPILOT1

# PX4 v1.14.0 official: major << 24 | minor << 16 | patch << 8 | FIRMWARE_VERSION_TYPE_OFFICIAL
FLIGHT_SW_VERSION = (1 << 24) | (14 << 16) | (0 << 8) | 255
CAPABILITIES = (M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2)

# What a PX4 multicopter reports present, enabled and healthy (MAVSDK's health checks read gyro, accel, mag,
# GPS and PREARM_CHECK; "local position" has no bit of its own: AHRS + Z/XY position control stand for it).
SENSORS_PX4 = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL | M.MAV_SYS_STATUS_SENSOR_3D_MAG
               | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | M.MAV_SYS_STATUS_SENSOR_GPS
               | M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
               | M.MAV_SYS_STATUS_SENSOR_YAW_POSITION | M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
               | M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
               | M.MAV_SYS_STATUS_AHRS | M.MAV_SYS_STATUS_SENSOR_BATTERY | M.MAV_SYS_STATUS_PREARM_CHECK)

MAV_CMD_GET_HOME_POSITION = 410
MAV_CMD_DO_SET_MISSION_CURRENT = 224

PROFILES = ("normal", "onboard")
PARAM_BATCH = 10  # PARAM_VALUEs per receive-loop pass (~10 ms): the ~1200 parameters take about 1.2 s
MIN_STREAM_INTERVAL = 1.0 / 250.0  # s: SET_MESSAGE_INTERVAL faster than this is clamped
MAX_SCAN_PERIOD = 0.05  # s: change detection (landed state, mission) runs at least this often

SILENT_MSGS = frozenset({M.MAVLINK_MSG_ID_HEARTBEAT, M.MAVLINK_MSG_ID_SYSTEM_TIME, M.MAVLINK_MSG_ID_COMMAND_ACK,
                          M.MAVLINK_MSG_ID_RADIO_STATUS})
INT_PARAM_TYPES = {M.MAV_PARAM_TYPE_UINT8: "<B", M.MAV_PARAM_TYPE_INT8: "<b", M.MAV_PARAM_TYPE_UINT16: "<H",
                    M.MAV_PARAM_TYPE_INT16: "<h", M.MAV_PARAM_TYPE_UINT32: "<I", M.MAV_PARAM_TYPE_INT32: "<i"}
GLOBAL_FRAMES = (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_INT,
                  M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
LOCAL_FRAMES = (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_LOCAL_ENU)
TO_INT_FRAME = {M.MAV_FRAME_GLOBAL: M.MAV_FRAME_GLOBAL_INT,
                 M.MAV_FRAME_GLOBAL_RELATIVE_ALT: M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
TO_FLOAT_FRAME = {v: k for k, v in TO_INT_FRAME.items()}
MISSION_MSGS = frozenset({M.MAVLINK_MSG_ID_MISSION_COUNT, M.MAVLINK_MSG_ID_MISSION_ITEM_INT,
                           M.MAVLINK_MSG_ID_MISSION_ITEM, M.MAVLINK_MSG_ID_MISSION_REQUEST_LIST,
                           M.MAVLINK_MSG_ID_MISSION_REQUEST_INT, M.MAVLINK_MSG_ID_MISSION_REQUEST,
                           M.MAVLINK_MSG_ID_MISSION_ACK, M.MAVLINK_MSG_ID_MISSION_CLEAR_ALL,
                           M.MAVLINK_MSG_ID_MISSION_SET_CURRENT})
UINT16_MAX = 0xFFFF
INT16_MAX = 0x7FFF




# --- pure helpers (unit-tested) -------------------------------------------------------------------------

def encode_param(value, is_int: bool) -> Tuple[float, int]:
    """(param_value, param_type) of a PARAM_VALUE, PX4 bytewise: int32 bits in the float field for integers."""
    if is_int:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0], M.MAV_PARAM_TYPE_INT32
    return float(value), M.MAV_PARAM_TYPE_REAL32


def decode_param(raw: float, param_type: int):
    """Value a PARAM_SET carries: integer types bytewise from the float's bytes, REAL32 as the shortest decimal
    that is the same float32 (so 0.95 arrives as 0.95, not 0.949999988...); ValueError for other types."""
    fmt = INT_PARAM_TYPES.get(int(param_type))
    if fmt is not None:
        data = struct.pack("<f", raw)
        return struct.unpack(fmt, data[: struct.calcsize(fmt)])[0]
    if param_type in (M.MAV_PARAM_TYPE_REAL32, M.MAV_PARAM_TYPE_REAL64):
        f = float(raw)
        if not math.isfinite(f):
            return f
        bits = struct.pack("<f", f)
        for digits in range(6, 10):
            candidate = float(f"{f:.{digits}g}")
            if struct.pack("<f", candidate) == bits:
                return candidate
        return f
    raise ValueError(f"param_type {param_type} is not supported (use INT32 or REAL32)")


def wire_from_msg(m, is_int: bool) -> mission.Wire:
    """(frame, param1-4, x, y, z) of a MISSION_ITEM(_INT): degrees for global frames, metres for local ones."""
    frame = int(m.frame)
    x, y = float(m.x), float(m.y)
    if is_int and frame in GLOBAL_FRAMES:
        x, y = x / 1e7, y / 1e7
    elif is_int and frame in LOCAL_FRAMES:
        x, y = x / 1e4, y / 1e4
    return (frame, float(m.param1), float(m.param2), float(m.param3), float(m.param4), x, y, float(m.z))


def swap_bits(mask: int, a: int, b: int) -> int:
    has_a, has_b = bool(mask & a), bool(mask & b)
    mask &= ~(a | b)
    return mask | (b if has_a else 0) | (a if has_b else 0)


def setpoint_from_local_ned(type_mask: int, coordinate_frame: int, position: Sequence[float],
                            velocity: Sequence[float], acceleration: Sequence[float], yaw: float,
                            yaw_rate: float) -> Setpoint:
    """Setpoint from SET_POSITION_TARGET_LOCAL_NED fields (NED / FRD) for the flight controller (ENU / FLU).

    LOCAL_NED (1): vectors NED -> ENU, the x/y ignore bits swap with the axes. BODY_NED (8): PX4's heading-rotated
    level frame, x forward, y right, z down -> the controller's BODY frame (FLU axes turning with the heading).
    yaw is an absolute NED heading in every frame (-> ENU heading), yaw_rate changes sign (about down -> up).
    Other frames, FORCE with an acceleration, an empty setpoint: SetpointError with PX4's text, as
    :func:`setpoint_from_position_target` raises it; also NaN/inf and out-of-range values.
    """
    frame = int(coordinate_frame)
    mask = int(type_mask)
    conv = frames.frd_to_flu if frame == M.MAV_FRAME_BODY_NED else frames.ned_to_enu
    if frame == M.MAV_FRAME_LOCAL_NED:
        for a, b in ((IGNORE_PX, IGNORE_PY), (IGNORE_VX, IGNORE_VY), (IGNORE_AFX, IGNORE_AFY)):
            mask = swap_bits(mask, a, b)
    yaw_enu = frames.yaw_ned_to_enu(yaw) if math.isfinite(yaw) else yaw
    return setpoint_from_position_target(mask, frame, conv(position), conv(velocity), conv(acceleration),
                                         yaw_enu, -yaw_rate)


def clamp_int(value: float, lo: int, hi: int, default: int = 0) -> int:
    if value is None or not math.isfinite(value):
        return default
    return int(max(lo, min(hi, round(value))))


def time_boot_ms(t: float) -> int:
    return int(t * 1000.0) & 0xFFFFFFFF


def text_bytes(s: str, n: int) -> bytes:
    return s.encode("ascii", errors="replace")[:n]
