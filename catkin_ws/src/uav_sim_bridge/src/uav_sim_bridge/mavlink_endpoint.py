"""MAVLink v2 endpoint: the simulated vehicle speaks MAVLink over UDP the way PX4 SITL does (pymavlink).

Ground stations (QGroundControl, MAVProxy) and MAVLink SDKs (MAVSDK, pymavlink) connect with their PX4 defaults.
The endpoint shares the one flight controller of the simulator with the mavros-named ROS side: one vehicle
state, one mode, one parameter store, one mission, whichever side commands it.

Links (like PX4 SITL instance 0; every port is configurable, see :class:`MavlinkConfig`):

    name      bound (local) port    streams to            profile   PX4 SITL equivalent
    gcs       127.0.0.1:18570       127.0.0.1:14550       normal    ``mavlink start -u 18570 -r 4000000``
    offboard  127.0.0.1:14580       127.0.0.1:14540       onboard   ``mavlink start -u 14580 -o 14540 -m onboard``

Each link also replies and streams to every address that sends it a valid MAVLink packet (learned peers,
forgotten after ``peer_timeout`` s of silence), so ``udpout:`` clients on any port work too. Nothing binds
beyond 127.0.0.1 unless the caller passes another ``bind`` address.

Identity: system 1, component 1 (MAV_COMP_ID_AUTOPILOT1), MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, MAVLink 2 out
(MAVLink 1 and 2 in).

Streams (rates in Hz of *sim* time, PX4's MAVLINK_MODE_NORMAL / _ONBOARD defaults, ATTITUDE 50 instead of 100
on onboard), each also capped at the same rate in *wall* time so nothing floods at rtf >> 1:

    SYS_STATUS 1/5, ATTITUDE 15/50, ATTITUDE_QUATERNION -/50, LOCAL_POSITION_NED 1/30, GLOBAL_POSITION_INT 5/50,
    GPS_RAW_INT 1/10, HOME_POSITION 0.5/0.5, EXTENDED_SYS_STATE 1/5 (and on every change), ALTITUDE 1/10,
    BATTERY_STATUS 0.5/0.5, MISSION_CURRENT 1/1 (and on every change), MISSION_ITEM_REACHED on every change.

HEARTBEAT goes out at 1 Hz of *wall* clock from the receive thread (and at once on a mode/arming change), so a
GCS never declares the link lost at rtf != 1 or while physics is paused. time_boot_ms / time_usec are sim time.
SET_MESSAGE_INTERVAL (per link, as PX4: interval in us, -1 off, 0 default) and REQUEST_MESSAGE (sent once)
cover every streamed message; REQUEST_MESSAGE also HEARTBEAT and AUTOPILOT_VERSION. (PROTOCOL_VERSION is not in
pymavlink 2.4.50's dialects: MAV_CMD_REQUEST_PROTOCOL_VERSION is UNSUPPORTED and GCSs fall back on the heartbeat.)

Frames: the simulator is ENU/FLU (REP-103); MAVLink is NED/FRD. LOCAL_POSITION_NED = the FCU's estimated
position (``Simulator.estimated_state()``, the pose mavros shows on local_position/pose) converted ENU->NED;
attitudes are ``frames.quat_enu_flu_to_ned_frd`` of the estimated attitude, body rates FLU->FRD.

Accepted:
    COMMAND_LONG / COMMAND_INT -> COMMAND_ACK: everything :func:`uav_sim_bridge.commands.execute_command_long`
        does (arm/disarm incl. force 21196, DO_SET_MODE with PX4 main/sub modes, NAV_TAKEOFF (param7 AMSL,
        NaN = MIS_TAKEOFF_ALT), NAV_LAND, NAV_RETURN_TO_LAUNCH), plus SET_MESSAGE_INTERVAL, REQUEST_MESSAGE,
        REQUEST_AUTOPILOT_CAPABILITIES (-> AUTOPILOT_VERSION), GET_HOME_POSITION and DO_SET_MISSION_CURRENT.
        A command the vehicle refuses gets MAV_RESULT_DENIED plus a STATUSTEXT with the reason; an unknown one
        MAV_RESULT_UNSUPPORTED. Never silence (except for commands addressed to another system/component).
    SET_MODE: base_mode with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and a PX4 custom_mode -> COMMAND_ACK for
        MAV_CMD_DO_SET_MODE (as PX4 answers it).
    SET_POSITION_TARGET_LOCAL_NED: MAV_FRAME_LOCAL_NED (1), LOCAL_OFFSET_NED (7), BODY_NED (8),
        BODY_OFFSET_NED (9), the same type_mask semantics as mavros' setpoint_raw/local (see
        :func:`setpoint_from_local_ned`). Non-finite or out-of-range values, FORCE or unknown frames: dropped
        and counted (``stats['dropped_setpoints']``), the last valid setpoint stays, as on the ROS side.
    Parameter protocol: PARAM_REQUEST_LIST (every PARAM_VALUE with param_count / param_index, index = position
        in the sorted names), PARAM_REQUEST_READ (by id, or by index when param_index >= 0), PARAM_SET (->
        PARAM_VALUE echo with the value now in force, plus a STATUSTEXT when refused). The store is the
        flight controller's, so mavros' param/get|set see the same values. Encoding as PX4
        (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE): integer parameters are MAV_PARAM_TYPE_INT32 with the
        int32 bytes copied into the float field (``struct.pack('<i')`` read back as ``'<f'``), floats are
        MAV_PARAM_TYPE_REAL32. A PARAM_SET for an integer parameter is decoded bytewise when its param_type is
        an integer type and as a plain number when it is REAL32/REAL64.
    Mission protocol (mission_type MISSION; FENCE/RALLY lists are empty and can only be cleared): upload
        MISSION_COUNT -> MISSION_REQUEST_INT ... MISSION_ITEM_INT (or MISSION_ITEM) -> MISSION_ACK, with the
        request repeated every ``mission_retry`` s and the upload abandoned (MISSION_ACK OPERATION_CANCELLED,
        ``stats['mission_timeouts']``) after ``mission_timeout`` s without progress; download
        MISSION_REQUEST_LIST -> MISSION_COUNT, MISSION_REQUEST_INT / MISSION_REQUEST -> MISSION_ITEM_INT /
        MISSION_ITEM (frame GLOBAL_RELATIVE_ALT(_INT)); MISSION_CLEAR_ALL; MISSION_SET_CURRENT (0 restarts the
        mission; jumping to another item is not supported and is answered with a STATUSTEXT). Frames accepted:
        GLOBAL(_INT) 0/5, GLOBAL_RELATIVE_ALT(_INT) 3/6, LOCAL_NED 1, LOCAL_ENU 4 (MISSION_ITEM_INT local x/y
        scaled by 1e4 as MAVLink defines), MISSION 2 for RTL. Commands: the flight controller's MissionCommand
        set (NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF);
        anything else is answered MAV_MISSION_UNSUPPORTED.
    TIMESYNC (answered with sim time), HEARTBEAT / SYSTEM_TIME / COMMAND_ACK / RADIO_STATUS (accepted silently).

Bad input: every datagram is parsed on its own; garbage, bad CRC, truncated packets count in
``stats['packets_bad']``, valid messages the endpoint does not handle in ``stats['unknown_msgs']``; both are
otherwise ignored. Messages for another target_system / target_component are ignored (``not_for_us``).

Threads: one receive thread (select with a 50 ms timeout) answers requests; the owner's sim loop calls
:meth:`MavlinkEndpoint.tick` after each physics step for the streams (a float comparison when nothing is due).
Every access to the simulator happens under ``owner.lock``. Setpoints from MAVLink are applied at once (they do
not take part in the ROS side's ``~lockstep`` gating).
"""
from __future__ import annotations

import logging
import math
import select
import socket
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from pymavlink.dialects.v20 import common as mavlink2

from uav_sim_bridge import frames
from uav_sim_bridge.fcu import commands, mission, modes
from uav_sim_bridge.fcu.mission import MissionItem, MissionItemError
from uav_sim_bridge.fcu.setpoints import (ATT_IGNORE_ATTITUDE, ATT_THRUST_BODY_SET, FORCE, IGNORE_AFX, IGNORE_AFY,
                                      IGNORE_PX, IGNORE_PY, IGNORE_VX, IGNORE_VY, AttitudeSetpoint, Setpoint,
                                      SetpointError, attitude_setpoint_from_target, setpoint_from_global_target,
                                      setpoint_from_position_target)

M = mavlink2
Addr = Tuple[str, int]

SYSTEM_ID = 1
COMPONENT_ID = 1  # MAV_COMP_ID_AUTOPILOT1

# PX4 SITL instance 0 defaults (px4-rc.mavlink): GCS link and offboard (API) link.
PX4_GCS_LOCAL_PORT = 18570
PX4_GCS_REMOTE_PORT = 14550
PX4_OFFBOARD_LOCAL_PORT = 14580
PX4_OFFBOARD_REMOTE_PORT = 14540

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

# Streamed messages: msgid -> (normal Hz, onboard Hz), sim time. 0 = off by default on that profile.
STREAM_RATES: Dict[int, Tuple[float, float]] = {
    M.MAVLINK_MSG_ID_SYS_STATUS: (1.0, 5.0),
    M.MAVLINK_MSG_ID_ATTITUDE: (15.0, 50.0),
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: (0.0, 50.0),
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: (1.0, 30.0),
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: (5.0, 50.0),
    M.MAVLINK_MSG_ID_GPS_RAW_INT: (1.0, 10.0),
    M.MAVLINK_MSG_ID_HOME_POSITION: (0.5, 0.5),
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: (1.0, 5.0),
    M.MAVLINK_MSG_ID_ALTITUDE: (1.0, 10.0),
    M.MAVLINK_MSG_ID_BATTERY_STATUS: (0.5, 0.5),
    M.MAVLINK_MSG_ID_MISSION_CURRENT: (1.0, 1.0),
}
PROFILES = ("normal", "onboard")
PARAM_BATCH = 10  # PARAM_VALUEs per receive-loop pass (~10 ms): the ~1200 parameters take about 1.2 s
MIN_STREAM_INTERVAL = 1.0 / 250.0  # s: SET_MESSAGE_INTERVAL faster than this is clamped
MAX_SCAN_PERIOD = 0.05  # s: change detection (landed state, mission) runs at least this often

_SILENT_MSGS = frozenset({M.MAVLINK_MSG_ID_HEARTBEAT, M.MAVLINK_MSG_ID_SYSTEM_TIME, M.MAVLINK_MSG_ID_COMMAND_ACK,
                          M.MAVLINK_MSG_ID_RADIO_STATUS})
_INT_PARAM_TYPES = {M.MAV_PARAM_TYPE_UINT8: "<B", M.MAV_PARAM_TYPE_INT8: "<b", M.MAV_PARAM_TYPE_UINT16: "<H",
                    M.MAV_PARAM_TYPE_INT16: "<h", M.MAV_PARAM_TYPE_UINT32: "<I", M.MAV_PARAM_TYPE_INT32: "<i"}
_GLOBAL_FRAMES = (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_INT,
                  M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
_LOCAL_FRAMES = (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_LOCAL_ENU)
_TO_INT_FRAME = {M.MAV_FRAME_GLOBAL: M.MAV_FRAME_GLOBAL_INT,
                 M.MAV_FRAME_GLOBAL_RELATIVE_ALT: M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
_TO_FLOAT_FRAME = {v: k for k, v in _TO_INT_FRAME.items()}
_MISSION_MSGS = frozenset({M.MAVLINK_MSG_ID_MISSION_COUNT, M.MAVLINK_MSG_ID_MISSION_ITEM_INT,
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
    fmt = _INT_PARAM_TYPES.get(int(param_type))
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
    if is_int and frame in _GLOBAL_FRAMES:
        x, y = x / 1e7, y / 1e7
    elif is_int and frame in _LOCAL_FRAMES:
        x, y = x / 1e4, y / 1e4
    return (frame, float(m.param1), float(m.param2), float(m.param3), float(m.param4), x, y, float(m.z))


def _swap_bits(mask: int, a: int, b: int) -> int:
    has_a, has_b = bool(mask & a), bool(mask & b)
    mask &= ~(a | b)
    return mask | (b if has_a else 0) | (a if has_b else 0)


def setpoint_from_local_ned(type_mask: int, coordinate_frame: int, position: Sequence[float],
                            velocity: Sequence[float], acceleration: Sequence[float], yaw: float,
                            yaw_rate: float) -> Setpoint:
    """Setpoint from SET_POSITION_TARGET_LOCAL_NED fields (NED / FRD) for the flight controller (ENU / FLU).

    LOCAL_NED (1) / LOCAL_OFFSET_NED (7): vectors NED -> ENU, the x/y ignore bits swap with the axes.
    BODY_NED (8) / BODY_OFFSET_NED (9): PX4's heading-rotated level frame, x forward, y right, z down -> the
    controller's BODY frames (FLU axes turning with the heading; a position is an offset from the vehicle).
    yaw is absolute in every frame (NED heading -> ENU heading), yaw_rate changes sign (about down -> up).
    Raises SetpointError as setpoint_from_position_target does (NaN/inf, FORCE, unknown frame, ...).
    """
    frame = int(coordinate_frame)
    mask = int(type_mask)
    if frame in (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_LOCAL_OFFSET_NED):
        conv = frames.ned_to_enu
        for a, b in ((IGNORE_PX, IGNORE_PY), (IGNORE_VX, IGNORE_VY), (IGNORE_AFX, IGNORE_AFY)):
            mask = _swap_bits(mask, a, b)
    elif frame in (M.MAV_FRAME_BODY_NED, M.MAV_FRAME_BODY_OFFSET_NED):
        conv = frames.frd_to_flu
    else:
        raise SetpointError(f"coordinate_frame {frame} not supported (use MAV_FRAME_LOCAL_NED 1, "
                            "LOCAL_OFFSET_NED 7, BODY_NED 8 or BODY_OFFSET_NED 9)")
    if mask & FORCE:
        raise SetpointError("type_mask FORCE (512): force setpoints are not supported")
    yaw_enu = frames.yaw_ned_to_enu(yaw) if math.isfinite(yaw) else yaw
    return setpoint_from_position_target(mask, frame, conv(position), conv(velocity), conv(acceleration),
                                         yaw_enu, -yaw_rate)


def _clamp_int(value: float, lo: int, hi: int, default: int = 0) -> int:
    if value is None or not math.isfinite(value):
        return default
    return int(max(lo, min(hi, round(value))))


def _time_boot_ms(t: float) -> int:
    return int(t * 1000.0) & 0xFFFFFFFF


def _text(s: str, n: int) -> bytes:
    return s.encode("ascii", errors="replace")[:n]


# --- configuration ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class LinkConfig:
    """One UDP link: the local port it binds (0 = any free port), the port it streams to on ``remote_host``
    (0 = only to learned peers) and the stream profile ('normal' = PX4's GCS defaults, 'onboard' = API)."""

    name: str
    local_port: int
    remote_port: int
    profile: str = "normal"


@dataclass(frozen=True)
class MavlinkConfig:
    """Endpoint configuration; the defaults are PX4 SITL instance 0 on loopback."""

    bind: str = "127.0.0.1"
    remote_host: str = "127.0.0.1"
    links: Tuple[LinkConfig, ...] = (
        LinkConfig("gcs", PX4_GCS_LOCAL_PORT, PX4_GCS_REMOTE_PORT, "normal"),
        LinkConfig("offboard", PX4_OFFBOARD_LOCAL_PORT, PX4_OFFBOARD_REMOTE_PORT, "onboard"),
    )
    system_id: int = SYSTEM_ID
    component_id: int = COMPONENT_ID
    heartbeat_period: float = 1.0  # s, wall clock
    mission_retry: float = 0.5  # s (wall) before the expected mission item is requested again
    mission_timeout: float = 5.0  # s (wall) without progress before an upload is abandoned (PX4: 5 s)
    peer_timeout: float = 30.0  # s (wall) of silence before a learned peer is no longer streamed to
    max_peers: int = 8  # per link

    @staticmethod
    def px4_sitl(bind: str = "127.0.0.1", gcs_port: int = PX4_GCS_LOCAL_PORT,
                 gcs_remote_port: int = PX4_GCS_REMOTE_PORT, offboard_port: int = PX4_OFFBOARD_LOCAL_PORT,
                 offboard_remote_port: int = PX4_OFFBOARD_REMOTE_PORT, remote_host: str = "127.0.0.1",
                 **kwargs) -> "MavlinkConfig":
        """The two PX4 SITL links; a local port < 0 leaves that link out."""
        links = []
        if gcs_port >= 0:
            links.append(LinkConfig("gcs", int(gcs_port), int(gcs_remote_port), "normal"))
        if offboard_port >= 0:
            links.append(LinkConfig("offboard", int(offboard_port), int(offboard_remote_port), "onboard"))
        return MavlinkConfig(bind=bind, remote_host=remote_host, links=tuple(links), **kwargs)


@dataclass
class _Stream:
    default_interval: float
    interval: float
    next_sim: float = 0.0
    next_wall: float = 0.0


@dataclass
class _Link:
    config: LinkConfig
    sock: socket.socket
    mav: "M.MAVLink"
    streams: Dict[int, _Stream]
    default_remote: Optional[Addr]
    peers: Dict[Addr, float] = field(default_factory=dict)  # address -> wall time last heard
    lock: threading.Lock = field(default_factory=threading.Lock)

    @property
    def local_address(self) -> Addr:
        return self.sock.getsockname()[:2]


@dataclass
class _Upload:
    link: _Link
    addr: Addr
    sysid: int
    compid: int
    count: int
    items: List = field(default_factory=list)
    last_progress: float = 0.0
    last_request: float = 0.0


class MavlinkEndpoint:
    """The simulated PX4's MAVLink side (see the module docstring).

    owner: anything with ``.sim`` (Simulator), ``.lock`` (the lock guarding it) and
    ``.execute_command_long(command, params) -> (MAV_RESULT, reason)`` (SimNode, or a test stub around
    :func:`uav_sim_bridge.commands.execute_command_long`). The endpoint binds and starts its receive thread on
    construction; call :meth:`tick` from the sim loop and :meth:`close` at the end.
    """

    def __init__(self, owner, config: Optional[MavlinkConfig] = None,
                 log_info: Optional[Callable[[str], None]] = None,
                 log_warn: Optional[Callable[[str], None]] = None) -> None:
        self.owner = owner
        self.config = config or MavlinkConfig()
        logger = logging.getLogger("uav_sim_bridge.mavlink")
        self._log_info = log_info or logger.info
        self._log_warn = log_warn or logger.warning
        self._throttle: Dict[str, float] = {}
        self.stats: Dict[str, int] = {k: 0 for k in (
            "packets_ok", "packets_bad", "unknown_msgs", "dropped_setpoints", "setpoints", "commands",
            "not_for_us", "handler_errors", "mission_timeouts", "send_errors", "messages_sent")}
        self._stats_lock = threading.Lock()
        self.links: List[_Link] = []
        for lc in self.config.links:
            link = self._open_link(lc)
            if link is not None:
                self.links.append(link)
        self._by_sock = {link.sock: link for link in self.links}
        self._scan_period = MAX_SCAN_PERIOD
        self._recompute_scan_period()
        self._next_scan_sim = -math.inf
        self._next_scan_wall = -math.inf
        self._last_hb_key: Optional[Tuple[str, bool]] = None
        self._last_hb_change_wall = -math.inf
        self._last_landed: Optional[int] = None
        self._last_mission_seq: Optional[int] = None
        self._reached_cursor = owner.sim.fc.reached_since(0)[0]
        self._upload: Optional[_Upload] = None
        self._param_lock = threading.Lock()
        self._param_lists: Dict[Tuple[str, Addr], Tuple[_Link, int]] = {}  # PARAM_REQUEST_LIST in progress
        self._last_upload_done: Optional[Tuple[Addr, int, int]] = None  # (addr, count, result) for a lost ACK
        self._next_heartbeat = 0.0
        self._stop = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="mavlink_endpoint", daemon=True)
        self.owner.sim.fc.params.add_listener(self._on_param_changed)
        if self.links:
            self._thread.start()
            self._log_info("uav_sim_bridge: MAVLink " + self.describe())

    # --- public -------------------------------------------------------------------------------------------

    def describe(self) -> str:
        """One line per link: where it listens and where it streams."""
        parts = []
        for link in self.links:
            host, port = link.local_address
            to = (f"{link.default_remote[0]}:{link.default_remote[1]}" if link.default_remote else "learned peers")
            parts.append(f"{link.config.name} udp {host}:{port} -> {to} ({link.config.profile})")
        return "; ".join(parts) if parts else "no link bound"

    def local_port(self, name: str) -> int:
        """The UDP port a link actually bound (useful with local_port 0); KeyError if no such link."""
        for link in self.links:
            if link.config.name == name:
                return link.local_address[1]
        raise KeyError(f"no MAVLink link named {name!r} (have {', '.join(l.config.name for l in self.links)})")

    def tick(self, sim_time: Optional[float] = None) -> None:
        """Send the streams that are due; call after every physics step (cheap when nothing is due)."""
        if self._closed or not self.links:
            return
        if sim_time is None:
            sim_time = self.owner.sim.time
        if sim_time < self._next_scan_sim:
            return
        wall = time.monotonic()
        if wall < self._next_scan_wall:
            return
        self._next_scan_sim = sim_time + self._scan_period
        self._next_scan_wall = wall + self._scan_period * 0.9
        try:
            self._scan(sim_time, wall)
        except Exception as exc:  # never take the sim loop down
            self._count("handler_errors")
            self._warn_throttled("tick", f"uav_sim_bridge: MAVLink stream error: {exc!r}")

    def close(self) -> None:
        """Stop the receive thread and close the sockets (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self.owner.sim.fc.params.remove_listener(self._on_param_changed)
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for link in self.links:
            try:
                link.sock.close()
            except OSError:
                pass

    def __enter__(self) -> "MavlinkEndpoint":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- sockets ------------------------------------------------------------------------------------------

    def _open_link(self, lc: LinkConfig) -> Optional[_Link]:
        if lc.profile not in PROFILES:
            raise ValueError(f"MAVLink link {lc.name}: profile must be one of {PROFILES}, got {lc.profile!r}")
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((self.config.bind, int(lc.local_port)))
        except (OSError, OverflowError) as exc:  # in use, no such address, port out of range
            sock.close()
            self._log_warn(f"uav_sim_bridge: MAVLink link {lc.name} not started: cannot bind "
                           f"{self.config.bind}:{lc.local_port}: {exc}")
            return None
        sock.setblocking(False)
        mav = M.MAVLink(None, srcSystem=self.config.system_id, srcComponent=self.config.component_id)
        col = PROFILES.index(lc.profile)
        streams = {}
        for msgid, rates in STREAM_RATES.items():
            interval = 1.0 / rates[col] if rates[col] > 0.0 else 0.0
            streams[msgid] = _Stream(interval, interval)
        remote = (self.config.remote_host, int(lc.remote_port)) if lc.remote_port > 0 else None
        return _Link(lc, sock, mav, streams, remote)

    def _destinations(self, link: _Link) -> List[Addr]:
        with link.lock:
            out = [] if link.default_remote is None else [link.default_remote]
            out.extend(a for a in link.peers if a != link.default_remote)
        return out

    def _send(self, link: _Link, msg, addrs: Optional[Sequence[Addr]] = None) -> None:
        """Pack msg with the link's sequence number and send it to addrs (default: all its destinations)."""
        if addrs is None:
            addrs = self._destinations(link)
        if not addrs:
            return
        with link.lock:
            buf = msg.pack(link.mav)
            link.mav.seq = (link.mav.seq + 1) % 256
            for addr in addrs:
                try:
                    link.sock.sendto(buf, addr)
                    self._count("messages_sent")
                except OSError as exc:
                    self._count("send_errors")
                    self._warn_throttled("send", f"uav_sim_bridge: MAVLink send to {addr} failed: {exc}")

    def _count(self, key: str, n: int = 1) -> None:
        with self._stats_lock:
            self.stats[key] += n

    def _warn_throttled(self, key: str, text: str, period: float = 5.0) -> None:
        now = time.monotonic()
        if now - self._throttle.get(key, -math.inf) >= period:
            self._throttle[key] = now
            self._log_warn(text)

    # --- receive thread -----------------------------------------------------------------------------------

    def _run(self) -> None:
        socks = [link.sock for link in self.links]
        while not self._stop.is_set():
            try:
                readable, _, _ = select.select(socks, [], [], 0.01 if self._param_lists else 0.05)
            except (OSError, ValueError):
                if self._stop.is_set():
                    break
                time.sleep(0.05)
                continue
            for sock in readable:
                link = self._by_sock[sock]
                for _ in range(256):
                    try:
                        data, addr = sock.recvfrom(65535)
                    except (BlockingIOError, InterruptedError):
                        break
                    except OSError:
                        break  # e.g. an ICMP error reported on the socket; nothing to read
                    self._handle_datagram(link, data, addr[:2])
            try:
                self._periodic(time.monotonic())
            except Exception as exc:
                self._count("handler_errors")
                self._warn_throttled("periodic", f"uav_sim_bridge: MAVLink periodic error: {exc!r}")

    def _handle_datagram(self, link: _Link, data: bytes, addr: Addr) -> None:
        parser = M.MAVLink(None)
        parser.robust_parsing = True
        bad = False
        try:
            msgs = parser.parse_buffer(data) or []
        except Exception:
            msgs, bad = [], True
        if parser.buf_len() > 0:
            bad = True  # a truncated packet at the end of the datagram
        for m in msgs:
            msgid = m.get_msgId()
            if msgid == M.MAVLINK_MSG_ID_BAD_DATA:
                bad = True
                continue
            if msgid == M.MAVLINK_MSG_ID_UNKNOWN:
                self._count("unknown_msgs")  # an id this dialect does not know (its CRC cannot be checked)
                continue
            self._count("packets_ok")
            self._learn(link, addr)
            try:
                self._dispatch(link, addr, m)
            except Exception as exc:
                self._count("handler_errors")
                self._warn_throttled("handler", f"uav_sim_bridge: MAVLink {m.get_type()} from {addr} failed: "
                                                f"{exc!r}")
        if bad:
            self._count("packets_bad")
            self._warn_throttled("bad", f"uav_sim_bridge: MAVLink: malformed packet(s) from {addr[0]}:{addr[1]} "
                                        f"ignored ({self.stats['packets_bad']} so far)")

    def _learn(self, link: _Link, addr: Addr) -> None:
        now = time.monotonic()
        with link.lock:
            if addr not in link.peers and len(link.peers) >= self.config.max_peers:
                oldest = min(link.peers, key=link.peers.get)
                del link.peers[oldest]
            new = addr not in link.peers
            link.peers[addr] = now
        if new:
            self._log_info(f"uav_sim_bridge: MAVLink {link.config.name}: peer {addr[0]}:{addr[1]}")

    def _periodic(self, wall: float) -> None:
        if self._param_lists:
            self._send_param_batch()
        if wall >= self._next_heartbeat:
            self._next_heartbeat = wall + self.config.heartbeat_period
            self._send_heartbeats()
        with_lock_expired = []
        for link in self.links:
            with link.lock:
                for addr, heard in list(link.peers.items()):
                    if wall - heard > self.config.peer_timeout:
                        del link.peers[addr]
                        with_lock_expired.append((link, addr))
        for link, addr in with_lock_expired:
            self._log_info(f"uav_sim_bridge: MAVLink {link.config.name}: peer {addr[0]}:{addr[1]} silent, dropped")
        up = self._upload
        if up is not None:
            if wall - up.last_progress > self.config.mission_timeout:
                self._upload = None
                self._count("mission_timeouts")
                self._log_warn(f"uav_sim_bridge: MAVLink mission upload timed out at item "
                               f"{len(up.items)}/{up.count}")
                self._send(up.link, M.MAVLink_mission_ack_message(up.sysid, up.compid,
                                                                  M.MAV_MISSION_OPERATION_CANCELLED, 0), [up.addr])
                self._statustext(up.link, [up.addr], M.MAV_SEVERITY_WARNING, "Mission upload timed out")
            elif wall - up.last_request > self.config.mission_retry:
                self._request_item(up, wall)

    # --- dispatch -----------------------------------------------------------------------------------------

    def _for_us(self, m) -> bool:
        ts = getattr(m, "target_system", 0)
        tc = getattr(m, "target_component", 0)
        comps = (0, self.config.component_id)
        if m.get_msgId() in _MISSION_MSGS:
            comps += (M.MAV_COMP_ID_MISSIONPLANNER,)  # PX4's mission manager answers that one too
        if ts not in (0, self.config.system_id) or tc not in comps:
            self._count("not_for_us")
            return False
        return True

    def _dispatch(self, link: _Link, addr: Addr, m) -> None:
        msgid = m.get_msgId()
        handler = _HANDLERS.get(msgid)
        if handler is None:
            if msgid not in _SILENT_MSGS:
                self._count("unknown_msgs")
            return
        if msgid != M.MAVLINK_MSG_ID_TIMESYNC and not self._for_us(m):
            return
        handler(self, link, addr, m)

    # --- commands -----------------------------------------------------------------------------------------

    def _ack(self, link: _Link, addr: Addr, m, command: int, result: int, reason: str = "") -> None:
        self._send(link, M.MAVLink_command_ack_message(command, result, 0, 0, m.get_srcSystem(),
                                                       m.get_srcComponent()), [addr])
        if result != commands.MAV_RESULT_ACCEPTED and reason:
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, reason)

    def _on_command_long(self, link: _Link, addr: Addr, m) -> None:
        params = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
        self._command(link, addr, m, int(m.command), params)

    def _on_command_int(self, link: _Link, addr: Addr, m) -> None:
        params = commands.command_int_params(self.owner.sim, int(m.frame), (m.param1, m.param2, m.param3, m.param4),
                                             m.x, m.y, m.z)
        self._command(link, addr, m, int(m.command), params)

    def _command(self, link: _Link, addr: Addr, m, cmd: int, params: Sequence[float]) -> None:
        self._count("commands")
        after = None  # a message to send once the ACK is out
        reason = ""
        if cmd == commands.MAV_CMD_SET_MESSAGE_INTERVAL:
            result, reason = self._set_message_interval(link, params[0], params[1])
        elif cmd == commands.MAV_CMD_REQUEST_MESSAGE:
            after = self._build_requested(params[0])
            result = commands.MAV_RESULT_ACCEPTED if after is not None else commands.MAV_RESULT_UNSUPPORTED
            reason = "" if after is not None else f"message {params[0]:g} cannot be requested"
        elif cmd == commands.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            after, result = self._autopilot_version(), commands.MAV_RESULT_ACCEPTED
        elif cmd == MAV_CMD_GET_HOME_POSITION:
            after = self._build_requested(M.MAVLINK_MSG_ID_HOME_POSITION)
            result = commands.MAV_RESULT_ACCEPTED
        elif cmd == MAV_CMD_DO_SET_MISSION_CURRENT:
            result, reason = self._set_mission_current(params[0], reset=params[1] > 0.5)
            after = self._build_requested(M.MAVLINK_MSG_ID_MISSION_CURRENT)
        else:
            with self.owner.lock:
                try:
                    result, reason = self.owner.execute_command_long(cmd, tuple(params))
                except (ValueError, TypeError, OverflowError) as exc:
                    result, reason = commands.MAV_RESULT_FAILED, f"command {cmd} failed: {exc}"
        self._ack(link, addr, m, cmd, result, reason)
        if after is not None:
            self._send(link, after, [addr])
        if result == commands.MAV_RESULT_ACCEPTED:
            self._log_info(f"uav_sim_bridge: MAVLink command {cmd}: {reason or 'accepted'}")
        else:
            self._log_warn(f"uav_sim_bridge: MAVLink command {cmd} refused ({result}): {reason}")

    def _on_set_mode(self, link: _Link, addr: Addr, m) -> None:
        self._count("commands")
        if not m.base_mode & modes.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            result = commands.MAV_RESULT_DENIED
            reason = f"SET_MODE base_mode {m.base_mode} without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED is not supported"
        else:
            main, sub = (m.custom_mode >> 16) & 0xFF, (m.custom_mode >> 24) & 0xFF
            with self.owner.lock:
                result, reason = self.owner.execute_command_long(
                    commands.MAV_CMD_DO_SET_MODE, (float(m.base_mode), float(main), float(sub), 0.0, 0.0, 0.0, 0.0))
        self._ack(link, addr, m, commands.MAV_CMD_DO_SET_MODE, result, reason)

    def _set_message_interval(self, link: _Link, msgid_f: float, interval_us: float) -> Tuple[int, str]:
        if not (math.isfinite(msgid_f) and math.isfinite(interval_us)):
            return commands.MAV_RESULT_DENIED, "SET_MESSAGE_INTERVAL needs a message id and an interval"
        msgid = int(msgid_f)
        stream = link.streams.get(msgid)
        if stream is None:
            return commands.MAV_RESULT_UNSUPPORTED, f"message {msgid} is not streamed by this simulator"
        if interval_us < 0:
            stream.interval = 0.0
        elif interval_us == 0:
            stream.interval = stream.default_interval
        else:
            stream.interval = max(MIN_STREAM_INTERVAL, interval_us * 1e-6)
        stream.next_sim = stream.next_wall = 0.0
        self._recompute_scan_period()
        self._next_scan_sim = self._next_scan_wall = -math.inf
        return commands.MAV_RESULT_ACCEPTED, f"message {msgid} every {stream.interval:g} s"

    def _recompute_scan_period(self) -> None:
        intervals = [s.interval for link in self.links for s in link.streams.values() if s.interval > 0.0]
        self._scan_period = min([MAX_SCAN_PERIOD] + intervals)

    # --- setpoints ----------------------------------------------------------------------------------------

    def _on_set_position_target(self, link: _Link, addr: Addr, m) -> None:
        self._apply_setpoint(lambda: setpoint_from_local_ned(
            m.type_mask, m.coordinate_frame, (m.x, m.y, m.z), (m.vx, m.vy, m.vz), (m.afx, m.afy, m.afz), m.yaw,
            m.yaw_rate))

    def _on_set_position_target_global(self, link: _Link, addr: Addr, m) -> None:
        sim = self.owner.sim

        def convert() -> Setpoint:
            mask = int(m.type_mask)
            for a, b in ((IGNORE_VX, IGNORE_VY), (IGNORE_AFX, IGNORE_AFY)):
                mask = _swap_bits(mask, a, b)
            yaw = frames.yaw_ned_to_enu(m.yaw) if math.isfinite(m.yaw) else m.yaw
            with self.owner.lock:
                to_local = sim.global_to_local
                return setpoint_from_global_target(
                    mask, m.coordinate_frame, m.lat_int / 1e7, m.lon_int / 1e7, m.alt,
                    frames.ned_to_enu((m.vx, m.vy, m.vz)), frames.ned_to_enu((m.afx, m.afy, m.afz)), yaw,
                    -m.yaw_rate, to_local)

        self._apply_setpoint(convert)

    def _on_set_attitude_target(self, link: _Link, addr: Addr, m) -> None:
        def convert() -> AttitudeSetpoint:
            mask = int(m.type_mask)
            q = (0.0, 0.0, 0.0, 1.0)
            if not mask & ATT_IGNORE_ATTITUDE:
                if not all(math.isfinite(c) for c in m.q) or sum(c * c for c in m.q) < 1e-12:
                    raise SetpointError(f"attitude quaternion {tuple(m.q)} is NaN, inf or zero")
                q = frames.quat_ned_frd_to_enu_flu((m.q[1], m.q[2], m.q[3], m.q[0]))
            thrust = m.thrust
            if mask & ATT_THRUST_BODY_SET:  # PX4: the body thrust vector; a multicopter uses its -z part
                thrust = -float(getattr(m, "thrust_body", (0.0, 0.0, 0.0))[2])
            rates = frames.frd_to_flu((m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate))
            return attitude_setpoint_from_target(mask, q, rates, thrust)

        self._apply_setpoint(convert)

    def _apply_setpoint(self, convert: Callable[[], object]) -> None:
        """Convert and hand a setpoint to the FCU; a bad one is dropped, counted and logged (throttled)."""
        try:
            sp = convert()
        except (SetpointError, ValueError) as exc:
            self._count("dropped_setpoints")
            self._warn_throttled("setpoint", f"uav_sim_bridge: MAVLink setpoint dropped "
                                             f"({self.stats['dropped_setpoints']} so far), keeping the last valid "
                                             f"one: {exc}", 2.0)
            return
        with self.owner.lock:
            fc, t = self.owner.sim.fc, self.owner.sim.time
            ok, reason = (fc.set_attitude_setpoint(sp, t) if isinstance(sp, AttitudeSetpoint)
                          else fc.set_setpoint(sp, t))
        if ok:
            self._count("setpoints")
        else:
            self._count("dropped_setpoints")
            self._warn_throttled("setpoint", f"uav_sim_bridge: MAVLink setpoint refused: {reason}", 2.0)

    def _on_manual_control(self, link: _Link, addr: Addr, m) -> None:
        """MANUAL_CONTROL (a GCS virtual joystick, PX4's COM_RC_IN_MODE joystick input): x, y, r -1000..1000,
        z 0..1000 (500 = centre); used by POSCTL and ALTCTL."""
        with self.owner.lock:
            ok, reason = self.owner.sim.fc.set_manual_control(m.x / 1000.0, m.y / 1000.0, m.z / 1000.0,
                                                              m.r / 1000.0, self.owner.sim.time)
        if not ok:
            self._count("dropped_setpoints")
            self._warn_throttled("manual", f"uav_sim_bridge: MAVLink MANUAL_CONTROL dropped: {reason}", 2.0)

    # --- parameters ---------------------------------------------------------------------------------------

    def _param_value_msg(self, name: str):
        """PARAM_VALUE of one parameter (call under the lock), index and count as in the sorted list."""
        store = self.owner.sim.fc.params
        value, ptype = encode_param(store.get(name), store.spec(name).is_int)
        return M.MAVLink_param_value_message(_text(name, 16), value, ptype, store.count(), store.index(name))

    def _on_param_request_list(self, link: _Link, addr: Addr, m) -> None:
        """Queue the whole list for this peer; _send_param_batch paces it (PX4 streams it, too)."""
        with self._param_lock:
            self._param_lists[(link.config.name, addr)] = (link, 0)

    def _send_param_batch(self) -> None:
        """Up to PARAM_BATCH PARAM_VALUEs of each pending list (every receive-loop pass, about 10 ms)."""
        with self._param_lock:
            pending = list(self._param_lists.items())
        for key, (link, start) in pending:
            with self.owner.lock:
                names = self.owner.sim.fc.param_names()
                stop = min(start + PARAM_BATCH, len(names))
                msgs = [self._param_value_msg(names[i]) for i in range(start, stop)]
            for msg in msgs:
                self._send(link, msg, [key[1]])
            with self._param_lock:
                if self._param_lists.get(key, (None, -1))[1] == start:  # not restarted meanwhile
                    if stop >= len(names):
                        del self._param_lists[key]
                    else:
                        self._param_lists[key] = (link, stop)

    def _on_param_request_read(self, link: _Link, addr: Addr, m) -> None:
        with self.owner.lock:
            names = self.owner.sim.fc.param_names()
            if m.param_index >= 0:
                name = names[m.param_index] if m.param_index < len(names) else None
            else:
                name = m.param_id if m.param_id in names else None
            msg = self._param_value_msg(name) if name else None
        if msg is None:
            what = f"index {m.param_index}" if m.param_index >= 0 else f"'{m.param_id}'"
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, f"unknown parameter {what}")
            return
        self._send(link, msg, [addr])

    def _on_param_set(self, link: _Link, addr: Addr, m) -> None:
        """PARAM_SET: an accepted value is broadcast by _on_param_changed (as PX4 does); a refused one is echoed
        with the value in force, plus a STATUSTEXT; an unknown name gets only the STATUSTEXT (PX4 sends nothing)."""
        name = m.param_id
        with self.owner.lock:
            fc = self.owner.sim.fc
            if not fc.has_param(name):
                ok, reason = False, f"unknown parameter '{name}'"
            else:
                try:
                    ok, reason = fc.set_param(name, decode_param(m.param_value, m.param_type))
                except (ValueError, struct.error) as exc:
                    ok, reason = False, f"{name}: {exc}"
            echo = None if ok or not fc.has_param(name) else self._param_value_msg(name)
        if echo is not None:
            self._send(link, echo)
        if ok:
            self._log_info(f"uav_sim_bridge: MAVLink param {reason}")
        else:
            self._log_warn(f"uav_sim_bridge: MAVLink PARAM_SET refused: {reason}")
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, reason)

    def _on_param_changed(self, name: str, value) -> None:
        """ParamStore listener: every accepted change (MAVLink, mavros, boot) goes out on every link."""
        if self._closed:
            return
        with self.owner.lock:
            msg = self._param_value_msg(name)
        for link in self.links:
            self._send(link, msg)

    # --- missions -----------------------------------------------------------------------------------------

    def _mission_ack(self, link: _Link, addr: Addr, m, result: int, mission_type: int = 0) -> None:
        self._send(link, M.MAVLink_mission_ack_message(m.get_srcSystem(), m.get_srcComponent(), result,
                                                       mission_type), [addr])

    def _on_mission_count(self, link: _Link, addr: Addr, m) -> None:
        mtype = getattr(m, "mission_type", 0)
        up = self._upload
        if up is not None and (up.addr != addr or up.link is not link):
            self._mission_ack(link, addr, m, M.MAV_MISSION_DENIED, mtype)
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, "Mission upload busy with another client")
            return
        if mtype != M.MAV_MISSION_TYPE_MISSION:
            self._mission_ack(link, addr, m, M.MAV_MISSION_ACCEPTED if m.count == 0 else M.MAV_MISSION_UNSUPPORTED,
                              mtype)
            return
        if m.count == 0:
            self._upload = None
            with self.owner.lock:
                self.owner.sim.fc.clear_mission()
            self._mission_ack(link, addr, m, M.MAV_MISSION_ACCEPTED)
            return
        now = time.monotonic()
        self._upload = _Upload(link, addr, m.get_srcSystem(), m.get_srcComponent(), int(m.count), last_progress=now)
        self._request_item(self._upload, now)

    def _request_item(self, up: _Upload, wall: float) -> None:
        up.last_request = wall
        self._send(up.link, M.MAVLink_mission_request_int_message(up.sysid, up.compid, len(up.items), 0), [up.addr])

    def _on_mission_item(self, link: _Link, addr: Addr, m) -> None:
        is_int = m.get_msgId() == M.MAVLINK_MSG_ID_MISSION_ITEM_INT
        up = self._upload
        if up is None or up.addr != addr or up.link is not link:
            done = self._last_upload_done
            if done is not None and done[0] == addr and m.seq == done[1] - 1:
                self._mission_ack(link, addr, m, done[2])  # our final ACK got lost: repeat it
            return
        if getattr(m, "mission_type", 0) != M.MAV_MISSION_TYPE_MISSION:
            return
        now = time.monotonic()
        if m.seq != len(up.items):
            if m.seq > len(up.items):
                self._request_item(up, now)  # out of order: ask again for the one we need
            return  # a duplicate of an item we already have
        up.items.append((is_int, m))
        up.last_progress = now
        if len(up.items) < up.count:
            self._request_item(up, now)
            return
        self._upload = None
        result, reason = self._finish_upload(up)
        self._last_upload_done = (addr, up.count, result)
        self._mission_ack(link, addr, m, result)
        if result != M.MAV_MISSION_ACCEPTED:
            self._log_warn(f"uav_sim_bridge: MAVLink mission upload refused: {reason}")
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, reason)
        else:
            self._log_info(f"uav_sim_bridge: MAVLink {reason}")
            self._last_mission_seq = None  # announce MISSION_CURRENT on the next scan

    def _finish_upload(self, up: _Upload) -> Tuple[int, str]:
        with self.owner.lock:
            sim = self.owner.sim
            home = sim.fc.home if sim.fc.home is not None else (0.0, 0.0, 0.0)
            items = []
            for seq, (is_int, m) in enumerate(up.items):
                try:
                    items.append(mission.item_from_wire(wire_from_msg(m, is_int), int(m.command),
                                                        sim.origin_geodetic, home))
                except MissionItemError as exc:
                    return exc.result, f"item {seq}: {exc}"
            ok, reason = sim.fc.upload_mission(items)
        return (M.MAV_MISSION_ACCEPTED if ok else M.MAV_MISSION_ERROR), reason

    def _on_mission_request_list(self, link: _Link, addr: Addr, m) -> None:
        mtype = getattr(m, "mission_type", 0)
        with self.owner.lock:
            count = len(self.owner.sim.fc.mission_items) if mtype == M.MAV_MISSION_TYPE_MISSION else 0
        self._send(link, M.MAVLink_mission_count_message(m.get_srcSystem(), m.get_srcComponent(), count, mtype),
                   [addr])

    def _on_mission_request(self, link: _Link, addr: Addr, m) -> None:
        as_int = m.get_msgId() == M.MAVLINK_MSG_ID_MISSION_REQUEST_INT
        mtype = getattr(m, "mission_type", 0)
        with self.owner.lock:  # a download during an upload is answered from the mission in force
            fc = self.owner.sim.fc
            items = fc.mission_items if mtype == M.MAV_MISSION_TYPE_MISSION else ()
            if not 0 <= m.seq < len(items):
                msg = None
            else:
                msg = self._mission_item_msg(m, m.seq, items[m.seq], m.seq == fc.mission_seq, as_int)
        if msg is None:
            self._mission_ack(link, addr, m, M.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        self._send(link, msg, [addr])

    def _mission_item_msg(self, req, seq: int, it: MissionItem, current: bool, as_int: bool):
        """MISSION_ITEM(_INT) of a stored item: what was uploaded, in the encoding the request asks for."""
        frame, p1, p2, p3, p4, x, y, z = mission.item_to_wire(it)
        ts, tc = req.get_srcSystem(), req.get_srcComponent()
        if as_int:
            frame = _TO_INT_FRAME.get(frame, frame)
            scale = 1e7 if frame in _GLOBAL_FRAMES else (1e4 if frame in _LOCAL_FRAMES else 1.0)
            xi, yi = (_clamp_int(v * scale, -2 ** 31, 2 ** 31 - 1) for v in (x, y))
            return M.MAVLink_mission_item_int_message(ts, tc, seq, frame, int(it.command), int(current), 1,
                                                      p1, p2, p3, p4, xi, yi, float(z), 0)
        frame = _TO_FLOAT_FRAME.get(frame, frame)
        return M.MAVLink_mission_item_message(ts, tc, seq, frame, int(it.command), int(current), 1,
                                              p1, p2, p3, p4, x, y, float(z), 0)

    def _on_mission_ack(self, link: _Link, addr: Addr, m) -> None:
        up = self._upload
        if up is not None and up.addr == addr and up.link is link:
            self._upload = None  # the client cancelled (or failed) its upload
            self._log_warn(f"uav_sim_bridge: MAVLink mission upload ended by the client (MISSION_ACK {m.type})")
        # otherwise: the end of a download, nothing to do

    def _on_mission_clear_all(self, link: _Link, addr: Addr, m) -> None:
        mtype = getattr(m, "mission_type", 0)
        if mtype in (M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_ALL):
            with self.owner.lock:
                self.owner.sim.fc.clear_mission()
            self._last_mission_seq = None
        self._mission_ack(link, addr, m, M.MAV_MISSION_ACCEPTED, mtype)

    def _set_mission_current(self, seq_f: float, reset: bool = False) -> Tuple[int, str]:
        """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT: make an item current (-1 = unchanged, reset restarts)."""
        if not math.isfinite(seq_f):
            return commands.MAV_RESULT_DENIED, "mission item number must be finite"
        seq = int(seq_f)
        with self.owner.lock:
            fc = self.owner.sim.fc
            if seq == -1 and not reset:
                return commands.MAV_RESULT_ACCEPTED, "mission item unchanged"
            ok, reason = fc.set_mission_current(0 if reset else seq, self.owner.sim.time)
        self._last_mission_seq = None
        return (commands.MAV_RESULT_ACCEPTED if ok else commands.MAV_RESULT_DENIED), reason

    def _on_mission_set_current(self, link: _Link, addr: Addr, m) -> None:
        result, reason = self._set_mission_current(float(m.seq))
        if result != commands.MAV_RESULT_ACCEPTED:
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, reason)
        msg = self._build_requested(M.MAVLINK_MSG_ID_MISSION_CURRENT)
        if msg is not None:
            self._send(link, msg, [addr])

    # --- misc messages ------------------------------------------------------------------------------------

    def _on_timesync(self, link: _Link, addr: Addr, m) -> None:
        if m.tc1 != 0:
            return  # an answer to somebody's request, not a request
        with self.owner.lock:
            now_ns = int(self.owner.sim.time * 1e9)
        self._send(link, M.MAVLink_timesync_message(now_ns, m.ts1, m.get_srcSystem(), m.get_srcComponent()),
                   [addr])

    def _statustext(self, link: _Link, addrs: Optional[Sequence[Addr]], severity: int, text: str) -> None:
        self._send(link, M.MAVLink_statustext_message(severity, _text(text, 50), 0, 0), addrs)

    # --- streams ------------------------------------------------------------------------------------------

    def _send_heartbeats(self) -> None:
        with self.owner.lock:
            msg = self._heartbeat()
        for link in self.links:
            self._send(link, msg)

    def _scan(self, sim_time: float, wall: float) -> None:
        due: List[Tuple[_Link, int]] = []
        for link in self.links:
            for msgid, st in link.streams.items():
                if st.interval > 0.0 and sim_time >= st.next_sim and wall >= st.next_wall:
                    due.append((link, msgid))
                    st.next_sim += st.interval
                    if st.next_sim <= sim_time:
                        st.next_sim = sim_time + st.interval
                    st.next_wall = wall + st.interval * 0.9
        fc = self.owner.sim.fc
        with self.owner.lock:
            hb_key = (fc.mode, fc.armed)
            landed = int(fc.landed_state)
            mission_seq = fc.mission_seq
            self._reached_cursor, reached = fc.reached_since(self._reached_cursor)
            extra: List[int] = []
            heartbeat = None
            if hb_key != self._last_hb_key:
                if self._last_hb_key is not None and wall - self._last_hb_change_wall >= 0.02:
                    heartbeat = self._heartbeat()  # a mode or arming change is announced at once
                    self._last_hb_change_wall = wall
                    self._last_hb_key = hb_key
                elif self._last_hb_key is None:
                    self._last_hb_key = hb_key
            if landed != self._last_landed:
                self._last_landed = landed
                extra.append(M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE)
            if mission_seq != self._last_mission_seq:
                self._last_mission_seq = mission_seq
                extra.append(M.MAVLINK_MSG_ID_MISSION_CURRENT)
            reached_msgs = [M.MAVLink_mission_item_reached_message(seq) for seq in reached]
            if not due and not extra and heartbeat is None and not reached_msgs:
                return
            wanted = {msgid for _, msgid in due} | set(extra)
            built = {msgid: self._build(msgid) for msgid in wanted}
        for link in self.links:
            if heartbeat is not None:
                self._send(link, heartbeat)
            for msg in reached_msgs:
                self._send(link, msg)
            for msgid in extra:
                if built[msgid] is not None:
                    self._send(link, built[msgid])
        for link, msgid in due:
            if msgid not in extra and built[msgid] is not None:
                self._send(link, built[msgid])

    def _build_requested(self, msgid_f: float):
        """One message for REQUEST_MESSAGE (None if it cannot be requested)."""
        if not math.isfinite(msgid_f):
            return None
        msgid = int(msgid_f)
        if msgid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return self._autopilot_version()
        with self.owner.lock:
            if msgid == M.MAVLINK_MSG_ID_HEARTBEAT:
                return self._heartbeat()
            if msgid not in STREAM_RATES:
                return None
            return self._build(msgid)

    def _build(self, msgid: int):
        """A streamed message from the current state (call under the lock); None if it cannot be built now."""
        builder = _BUILDERS[msgid]
        try:
            return builder(self)
        except (ValueError, OverflowError, struct.error) as exc:  # e.g. a NaN state after a crash
            self._count("handler_errors")
            self._warn_throttled(f"build{msgid}", f"uav_sim_bridge: MAVLink message {msgid} not built: {exc!r}")
            return None

    def _battery_fraction(self) -> float:
        # The ROS node's battery model (SimNode._battery, drains while armed); full without one.
        return float(getattr(self.owner, "_battery", 1.0))

    def _heartbeat(self):
        fc = self.owner.sim.fc
        mode = fc.mode
        base = modes.base_mode(mode, fc.armed)
        return M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, base,
                                           modes.mode_to_custom(mode),
                                           M.MAV_STATE_ACTIVE if fc.armed else M.MAV_STATE_STANDBY, 3)

    def _autopilot_version(self):
        return M.MAVLink_autopilot_version_message(CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8,
                                                   [0] * 8, 0, 0, 0x5349_4D00_0000_0001, [0] * 18)

    def _msg_sys_status(self):
        b = self._battery_fraction()
        return M.MAVLink_sys_status_message(SENSORS_PX4, SENSORS_PX4, SENSORS_PX4, 250,
                                            _clamp_int((10.5 + 2.1 * b) * 1000.0, 0, UINT16_MAX - 1), -1,
                                            _clamp_int(100.0 * b, 0, 100), 0, 0, 0, 0, 0, 0)

    def _attitude_ned(self, est):
        q = frames.quat_enu_flu_to_ned_frd(est.orientation)
        return q, frames.flu_to_frd(est.angular_velocity)

    def _msg_attitude(self):
        sim = self.owner.sim
        est = sim.estimated_state()
        q, w = self._attitude_ned(est)
        roll, pitch, yaw = frames.euler_from_quat(q)
        return M.MAVLink_attitude_message(_time_boot_ms(sim.time), roll, pitch, yaw, w[0], w[1], w[2])

    def _msg_attitude_quaternion(self):
        sim = self.owner.sim
        est = sim.estimated_state()
        q, w = self._attitude_ned(est)
        return M.MAVLink_attitude_quaternion_message(_time_boot_ms(sim.time), q[3], q[0], q[1], q[2],
                                                     w[0], w[1], w[2], [0.0, 0.0, 0.0, 0.0])

    def _msg_local_position_ned(self):
        sim = self.owner.sim
        est = sim.estimated_state()
        p = frames.enu_to_ned(est.position)
        v = frames.enu_to_ned(est.velocity)
        return M.MAVLink_local_position_ned_message(_time_boot_ms(sim.time), p[0], p[1], p[2], v[0], v[1], v[2])

    def _msg_global_position_int(self):
        sim = self.owner.sim
        est = sim.estimated_state()
        home = sim.fc.home or (0.0, 0.0, 0.0)
        lat, lon, alt = sim.geodetic(est.position)
        v = frames.enu_to_ned(est.velocity)
        hdg = math.degrees(frames.yaw_enu_to_ned(frames.yaw_of(est.orientation))) % 360.0
        return M.MAVLink_global_position_int_message(
            _time_boot_ms(sim.time), _clamp_int(lat * 1e7, -900000000, 900000000),
            _clamp_int(lon * 1e7, -1800000000, 1800000000), _clamp_int(alt * 1000.0, -2 ** 31, 2 ** 31 - 1),
            _clamp_int((est.position[2] - home[2]) * 1000.0, -2 ** 31, 2 ** 31 - 1),
            _clamp_int(v[0] * 100.0, -INT16_MAX, INT16_MAX), _clamp_int(v[1] * 100.0, -INT16_MAX, INT16_MAX),
            _clamp_int(v[2] * 100.0, -INT16_MAX, INT16_MAX), _clamp_int(hdg * 100.0, 0, 35999))

    def _msg_gps_raw_int(self):
        sim = self.owner.sim
        est = sim.estimated_state()
        lat, lon, alt = sim.geodetic(est.position)
        v = frames.enu_to_ned(est.velocity)
        speed = math.hypot(v[0], v[1])
        cog = math.degrees(math.atan2(v[1], v[0])) % 360.0 if speed > 0.1 else 0.0
        h_acc = max(0.3, 2.0 * sim.config.gps_noise_sigma)
        alt_mm = _clamp_int(alt * 1000.0, -2 ** 31, 2 ** 31 - 1)
        return M.MAVLink_gps_raw_int_message(
            int(sim.time * 1e6), M.GPS_FIX_TYPE_3D_FIX, _clamp_int(lat * 1e7, -900000000, 900000000),
            _clamp_int(lon * 1e7, -1800000000, 1800000000), alt_mm, 80, 120,
            _clamp_int(speed * 100.0, 0, UINT16_MAX - 1), _clamp_int(cog * 100.0, 0, 35999), 12,
            alt_mm, _clamp_int(h_acc * 1000.0, 0, 2 ** 32 - 1), 500, 100, 0, 0)

    def _msg_home_position(self):
        sim = self.owner.sim
        home = sim.fc.home or (0.0, 0.0, 0.0)
        lat, lon, alt = sim.geodetic(home)
        h = frames.enu_to_ned(home)
        return M.MAVLink_home_position_message(
            _clamp_int(lat * 1e7, -900000000, 900000000), _clamp_int(lon * 1e7, -1800000000, 1800000000),
            _clamp_int(alt * 1000.0, -2 ** 31, 2 ** 31 - 1), h[0], h[1], h[2], [1.0, 0.0, 0.0, 0.0],
            0.0, 0.0, 0.0, int(sim.time * 1e6))

    def _msg_extended_sys_state(self):
        return M.MAVLink_extended_sys_state_message(M.MAV_VTOL_STATE_MC, int(self.owner.sim.fc.landed_state))

    def _msg_altitude(self):
        sim = self.owner.sim
        pos = sim.estimated_state().position
        home = sim.fc.home or (0.0, 0.0, 0.0)
        alt0 = sim.origin_geodetic[2]
        terrain = sim.terrain_height_local(pos[0], pos[1])
        true_z = sim.true_state().position[2] - sim.origin[2]
        return M.MAVLink_altitude_message(int(sim.time * 1e6), pos[2], alt0 + pos[2], pos[2], pos[2] - home[2],
                                          alt0 + terrain, true_z - terrain)

    def _msg_battery_status(self):
        b = self._battery_fraction()
        cell_mv = _clamp_int((10.5 + 2.1 * b) * 1000.0 / 3.0, 0, UINT16_MAX - 1)
        voltages = [cell_mv] * 3 + [UINT16_MAX] * 7
        return M.MAVLink_battery_status_message(0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO, INT16_MAX,
                                                voltages, -1, -1, -1, _clamp_int(100.0 * b, 0, 100), 0,
                                                M.MAV_BATTERY_CHARGE_STATE_OK, [0, 0, 0, 0], 0, 0)

    def _msg_mission_current(self):
        fc = self.owner.sim.fc
        count = len(fc.mission_items)
        return M.MAVLink_mission_current_message(max(fc.mission_seq, 0), count, 0, 0)


_HANDLERS: Dict[int, Callable] = {
    M.MAVLINK_MSG_ID_COMMAND_LONG: MavlinkEndpoint._on_command_long,
    M.MAVLINK_MSG_ID_COMMAND_INT: MavlinkEndpoint._on_command_int,
    M.MAVLINK_MSG_ID_SET_MODE: MavlinkEndpoint._on_set_mode,
    M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: MavlinkEndpoint._on_set_position_target,
    M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT: MavlinkEndpoint._on_set_position_target_global,
    M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET: MavlinkEndpoint._on_set_attitude_target,
    M.MAVLINK_MSG_ID_MANUAL_CONTROL: MavlinkEndpoint._on_manual_control,
    M.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: MavlinkEndpoint._on_param_request_list,
    M.MAVLINK_MSG_ID_PARAM_REQUEST_READ: MavlinkEndpoint._on_param_request_read,
    M.MAVLINK_MSG_ID_PARAM_SET: MavlinkEndpoint._on_param_set,
    M.MAVLINK_MSG_ID_MISSION_COUNT: MavlinkEndpoint._on_mission_count,
    M.MAVLINK_MSG_ID_MISSION_ITEM_INT: MavlinkEndpoint._on_mission_item,
    M.MAVLINK_MSG_ID_MISSION_ITEM: MavlinkEndpoint._on_mission_item,
    M.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: MavlinkEndpoint._on_mission_request_list,
    M.MAVLINK_MSG_ID_MISSION_REQUEST_INT: MavlinkEndpoint._on_mission_request,
    M.MAVLINK_MSG_ID_MISSION_REQUEST: MavlinkEndpoint._on_mission_request,
    M.MAVLINK_MSG_ID_MISSION_ACK: MavlinkEndpoint._on_mission_ack,
    M.MAVLINK_MSG_ID_MISSION_CLEAR_ALL: MavlinkEndpoint._on_mission_clear_all,
    M.MAVLINK_MSG_ID_MISSION_SET_CURRENT: MavlinkEndpoint._on_mission_set_current,
    M.MAVLINK_MSG_ID_TIMESYNC: MavlinkEndpoint._on_timesync,
}

_BUILDERS: Dict[int, Callable] = {
    M.MAVLINK_MSG_ID_SYS_STATUS: MavlinkEndpoint._msg_sys_status,
    M.MAVLINK_MSG_ID_ATTITUDE: MavlinkEndpoint._msg_attitude,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: MavlinkEndpoint._msg_attitude_quaternion,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: MavlinkEndpoint._msg_local_position_ned,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: MavlinkEndpoint._msg_global_position_int,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: MavlinkEndpoint._msg_gps_raw_int,
    M.MAVLINK_MSG_ID_HOME_POSITION: MavlinkEndpoint._msg_home_position,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: MavlinkEndpoint._msg_extended_sys_state,
    M.MAVLINK_MSG_ID_ALTITUDE: MavlinkEndpoint._msg_altitude,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: MavlinkEndpoint._msg_battery_status,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: MavlinkEndpoint._msg_mission_current,
}
