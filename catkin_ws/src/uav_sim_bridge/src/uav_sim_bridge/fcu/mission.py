"""Missions as PX4 takes them: which items an upload accepts, how they are stored, and how AUTO.MISSION flies them.

Acceptance follows PX4's mavlink_mission.cpp (``parse_mavlink_mission_item``): items with a position must use a
global frame, items without one MAV_FRAME_MISSION; any other command is MAV_MISSION_UNSUPPORTED, any other frame
MAV_MISSION_UNSUPPORTED_FRAME, a DO_SET_ROI with a bad mode MAV_MISSION_INVALID_PARAM1. Beyond PX4, the local
frames LOCAL_NED (1) and LOCAL_ENU (4) are accepted for position items and RTL (the thesis's scripts use them).
PX4 v1.14+ dropped NAV_LOITER_TURNS (2016) and DO_SET_SERVO (2023): both stay MAV_MISSION_UNSUPPORTED, as there.
A mission holds at most :data:`MAX_MISSION_ITEMS` items (PX4 SITL's mission storage); more is MAV_MISSION_NO_SPACE.

Execution follows PX4's navigator for a multicopter: waypoints with hold time and acceptance radius, takeoff,
land, RTL, loiter (unlimited, time, to altitude), NAV_DELAY, DO_JUMP with repeat counts, DO_CHANGE_SPEED (the
cruise speed of the mission), DO_SET_HOME, camera triggering (handed to the host), and the rest of PX4's DO items
accepted, logged and otherwise inert (ROI, mount/gimbal, video, actuators, land start marker). VTOL items are
accepted at upload and make the mission infeasible when AUTO.MISSION is engaged, as PX4's feasibility checker does.

Frames: MissionItem positions are map ENU (m); ``wire`` keeps the uploaded (frame, param1-4, x, y, z) so that a
download returns what was uploaded. No ROS and no pymavlink in here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Dict, Mapping, Optional, Protocol, Sequence, Tuple

from uav_common import frames
from uav_common.frames import Vec3, wrap_pi
from ..vehicle import VehicleState
from .bounds import MAX_POSITION_NORM
from .position_control import Targets

Wire = Tuple[int, float, float, float, float, float, float, float]  # frame, param1..4, x, y, z


class MissionCommand(IntEnum):
    """MAV_CMD values PX4 accepts in a mission (plus the two it no longer does, for clear refusals)."""

    NAV_WAYPOINT = 16
    NAV_LOITER_UNLIM = 17
    NAV_LOITER_TURNS = 18  # rejected by PX4 since 2016
    NAV_LOITER_TIME = 19
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    NAV_LOITER_TO_ALT = 31
    NAV_ROI = 80
    NAV_VTOL_TAKEOFF = 84
    NAV_VTOL_LAND = 85
    NAV_DELAY = 93
    CONDITION_DELAY = 112
    CONDITION_DISTANCE = 114
    DO_JUMP = 177
    DO_CHANGE_SPEED = 178
    DO_SET_HOME = 179
    DO_SET_SERVO = 183  # rejected by PX4 since v1.14
    DO_SET_ACTUATOR = 187
    DO_LAND_START = 189
    DO_SET_ROI_LOCATION = 195
    DO_SET_ROI_WPNEXT_OFFSET = 196
    DO_SET_ROI_NONE = 197
    DO_CONTROL_VIDEO = 200
    DO_SET_ROI = 201
    DO_DIGICAM_CONTROL = 203
    DO_MOUNT_CONFIGURE = 204
    DO_MOUNT_CONTROL = 205
    DO_SET_CAM_TRIGG_DIST = 206
    DO_GRIPPER = 211
    DO_SET_CAM_TRIGG_INTERVAL = 214
    OBLIQUE_SURVEY = 260
    SET_CAMERA_MODE = 530
    SET_CAMERA_FOCUS = 532
    SET_CAMERA_SOURCE = 534
    DO_GIMBAL_MANAGER_PITCHYAW = 1000
    DO_GIMBAL_MANAGER_CONFIGURE = 1001
    IMAGE_START_CAPTURE = 2000
    IMAGE_STOP_CAPTURE = 2001
    VIDEO_START_CAPTURE = 2500
    VIDEO_STOP_CAPTURE = 2501
    DO_TRIGGER_CONTROL = 2003
    DO_VTOL_TRANSITION = 3000
    CONDITION_GATE = 4501
    NAV_FENCE_RETURN_POINT = 5000
    NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
    NAV_FENCE_CIRCLE_INCLUSION = 5003
    NAV_FENCE_CIRCLE_EXCLUSION = 5004
    NAV_RALLY_POINT = 5100
    DO_WINCH = 42600


C = MissionCommand
# MAV_FRAME values and MAV_MISSION_RESULT codes (MAVLink common.xml).
FRAME_GLOBAL, FRAME_LOCAL_NED, FRAME_MISSION, FRAME_GLOBAL_REL_ALT, FRAME_LOCAL_ENU = 0, 1, 2, 3, 4
FRAME_GLOBAL_INT, FRAME_GLOBAL_REL_ALT_INT = 5, 6
GLOBAL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_REL_ALT, FRAME_GLOBAL_INT, FRAME_GLOBAL_REL_ALT_INT})
LOCAL_FRAMES = frozenset({FRAME_LOCAL_NED, FRAME_LOCAL_ENU})
MAV_MISSION_ACCEPTED, MAV_MISSION_ERROR, MAV_MISSION_UNSUPPORTED_FRAME, MAV_MISSION_UNSUPPORTED = 0, 1, 2, 3
MAV_MISSION_NO_SPACE, MAV_MISSION_INVALID, MAV_MISSION_INVALID_PARAM1 = 4, 5, 6
MAV_ROI_NONE, MAV_ROI_WPNEXT, MAV_ROI_WPINDEX, MAV_ROI_LOCATION = 0, 1, 2, 3

# PX4's parse_mavlink_mission_item: commands accepted with a global position ...
POSITION_COMMANDS = frozenset({
    C.NAV_WAYPOINT, C.NAV_LOITER_UNLIM, C.NAV_LOITER_TIME, C.NAV_LAND, C.NAV_TAKEOFF, C.NAV_LOITER_TO_ALT,
    C.NAV_ROI, C.DO_SET_ROI, C.DO_SET_ROI_LOCATION, C.NAV_VTOL_TAKEOFF, C.NAV_VTOL_LAND, C.CONDITION_GATE,
    C.NAV_FENCE_RETURN_POINT, C.NAV_FENCE_POLYGON_VERTEX_INCLUSION, C.NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    C.NAV_FENCE_CIRCLE_INCLUSION, C.NAV_FENCE_CIRCLE_EXCLUSION, C.NAV_RALLY_POINT})
# ... and with MAV_FRAME_MISSION (no position).
MISSION_FRAME_COMMANDS = frozenset({
    C.DO_JUMP, C.NAV_ROI, C.DO_SET_ROI, C.DO_WINCH, C.DO_GRIPPER, C.DO_CHANGE_SPEED, C.DO_SET_HOME, C.DO_LAND_START,
    C.DO_TRIGGER_CONTROL, C.DO_DIGICAM_CONTROL, C.DO_MOUNT_CONFIGURE, C.DO_MOUNT_CONTROL,
    C.DO_GIMBAL_MANAGER_PITCHYAW, C.SET_CAMERA_FOCUS, C.DO_GIMBAL_MANAGER_CONFIGURE, C.IMAGE_START_CAPTURE,
    C.IMAGE_STOP_CAPTURE, C.VIDEO_START_CAPTURE, C.VIDEO_STOP_CAPTURE, C.DO_CONTROL_VIDEO, C.DO_SET_CAM_TRIGG_DIST,
    C.OBLIQUE_SURVEY, C.DO_SET_CAM_TRIGG_INTERVAL, C.SET_CAMERA_MODE, C.SET_CAMERA_SOURCE, C.DO_VTOL_TRANSITION,
    C.NAV_DELAY, C.NAV_RETURN_TO_LAUNCH, C.DO_SET_ROI_WPNEXT_OFFSET, C.DO_SET_ROI_NONE, C.CONDITION_DELAY,
    C.CONDITION_DISTANCE, C.DO_SET_ACTUATOR})
FLOWN_POSITION_COMMANDS = frozenset({C.NAV_WAYPOINT, C.NAV_LOITER_UNLIM, C.NAV_LOITER_TIME, C.NAV_LAND,
                                     C.NAV_TAKEOFF, C.NAV_LOITER_TO_ALT})
CAMERA_COMMANDS = frozenset({C.IMAGE_START_CAPTURE, C.IMAGE_STOP_CAPTURE, C.DO_DIGICAM_CONTROL,
                             C.DO_SET_CAM_TRIGG_DIST, C.DO_SET_CAM_TRIGG_INTERVAL, C.DO_TRIGGER_CONTROL})
VTOL_COMMANDS = frozenset({C.NAV_VTOL_TAKEOFF, C.NAV_VTOL_LAND, C.DO_VTOL_TRANSITION})
# The most items a mission holds, on every path (MAVLink upload, mavros mission/push, code): PX4 SITL's mission
# storage. boards/px4/sitl/default.px4board:44 CONFIG_NUM_MISSION_ITMES_SUPPORTED=10000 sizes dataman's
# DM_KEY_WAYPOINTS_OFFBOARD_0/1 (dataman.h:75-76), which MavlinkMissionManager::MAX_COUNT (mavlink_mission.h:154)
# hands to current_max_item_count(); handle_mission_count (mavlink_mission.cpp:915-918) answers a larger
# MISSION_COUNT with MISSION_ACK MAV_MISSION_NO_SPACE and starts nothing. (Boards that do not set it get the
# navigator Kconfig default of 500; the Pixhawk 6 boards set 1000.)
MAX_MISSION_ITEMS = 10000
MAX_JUMPS_PER_STEP = 10  # PX4's MAX_JUMP_ITERATION: a chain of jumps that long is a loop, not a mission
LAND_ACCEPT_RADIUS = 0.5  # m: RTL / mission LAND start descending this close to the landing point


class MissionItemError(ValueError):
    """An item the upload refuses; result is the MAV_MISSION_RESULT PX4 answers with."""

    def __init__(self, result: int, reason: str) -> None:
        super().__init__(reason)
        self.result = result


@dataclass(frozen=True)
class MissionItem:
    """One mission item, position in map ENU (m).

    command: MissionCommand value. hold_time: NAV_WAYPOINT / NAV_LOITER_TIME / NAV_DELAY param1, s.
    acceptance_radius: NAV_WAYPOINT param2, m; None or 0 = NAV_ACC_RAD. yaw: heading at the item (rad ENU),
    None = keep the heading. params: param1..param4 as uploaded, param1..param7 for MAV_FRAME_MISSION items (DO
    items read them). wire: the uploaded
    (frame, param1-4, x, y, z), returned as it is by a download; None for items built in code (frame LOCAL_ENU).
    TAKEOFF climbs vertically to z; LAND flies to (x, y) and lands there; RTL and DO items ignore x, y, z (except
    DO_SET_HOME / DO_SET_ROI_LOCATION, whose location they hold).
    """

    x: float
    y: float
    z: float
    command: int = C.NAV_WAYPOINT
    hold_time: float = 0.0
    acceptance_radius: Optional[float] = None
    yaw: Optional[float] = None
    params: Tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    wire: Optional[Wire] = None


def check_accepted(frame: int, command: int, param1: float) -> None:
    """PX4's upload rule for one item; raises MissionItemError with PX4's result code."""
    if frame in GLOBAL_FRAMES or frame in LOCAL_FRAMES:
        allowed = POSITION_COMMANDS | ({C.NAV_RETURN_TO_LAUNCH} if frame in LOCAL_FRAMES else frozenset())
        if command not in allowed:
            raise MissionItemError(MAV_MISSION_UNSUPPORTED, f"MAV_CMD {command} not supported in frame {frame}")
        if command in (C.NAV_ROI, C.DO_SET_ROI) and int(param1) not in (MAV_ROI_LOCATION, MAV_ROI_NONE):
            raise MissionItemError(MAV_MISSION_INVALID_PARAM1, f"ROI mode {param1:g} needs no location")
    elif frame == FRAME_MISSION:
        if command not in MISSION_FRAME_COMMANDS:
            raise MissionItemError(MAV_MISSION_UNSUPPORTED, f"MAV_CMD {command} not supported in MAV_FRAME_MISSION")
        if command in (C.NAV_ROI, C.DO_SET_ROI) and int(param1) not in (MAV_ROI_NONE, MAV_ROI_WPNEXT, MAV_ROI_WPINDEX):
            raise MissionItemError(MAV_MISSION_INVALID_PARAM1, f"ROI mode {param1:g} needs a location")
    else:
        raise MissionItemError(MAV_MISSION_UNSUPPORTED_FRAME, f"frame {frame} not supported (global frames 0/3/5/6, "
                                                              "MAV_FRAME_MISSION 2, local 1/4)")


def position_from_frame(frame: int, x_lat: float, y_long: float, z_alt: float,
                        home_geodetic: Tuple[float, float, float], home_local: Sequence[float]) -> Vec3:
    """A mission item's coordinates -> map ENU (m); MissionItemError for NaN or a frame without a position."""
    if not all(math.isfinite(v) for v in (x_lat, y_long, z_alt)):
        raise MissionItemError(MAV_MISSION_INVALID, f"coordinates must be finite, got {(x_lat, y_long, z_alt)}")
    if frame == FRAME_LOCAL_ENU:
        return (x_lat, y_long, z_alt)
    if frame == FRAME_LOCAL_NED:
        return frames.ned_to_enu((x_lat, y_long, z_alt))
    if frame in GLOBAL_FRAMES:
        return frames.local_from_global(frame, x_lat, y_long, z_alt, home_geodetic, home_local[2])
    raise MissionItemError(MAV_MISSION_UNSUPPORTED_FRAME, f"frame {frame} has no position")


def item_from_wire(wire: Wire, command: int, home_geodetic: Tuple[float, float, float],
                   home_local: Sequence[float]) -> MissionItem:
    """MissionItem from an uploaded item (lat/lon in degrees, not 1e7); MissionItemError as PX4 refuses it."""
    frame, p1, p2, p3, p4, x, y, z = wire
    command = int(command)
    check_accepted(int(frame), command, p1)
    if command == C.NAV_RETURN_TO_LAUNCH or frame == FRAME_MISSION:
        xyz: Vec3 = tuple(home_local)  # type: ignore[assignment]
    else:
        if command == C.NAV_TAKEOFF and frame in GLOBAL_FRAMES and (
                not (math.isfinite(x) and math.isfinite(y)) or (x == 0.0 and y == 0.0)):
            x, y = home_geodetic[0], home_geodetic[1]  # a takeoff without a position climbs where the vehicle is
        xyz = position_from_frame(int(frame), x, y, z, home_geodetic, home_local)
    if math.sqrt(sum(c * c for c in xyz)) > MAX_POSITION_NORM:
        raise MissionItemError(MAV_MISSION_INVALID, f"position further than {MAX_POSITION_NORM:g} m")
    timed = command in (C.NAV_WAYPOINT, C.NAV_LOITER_TIME, C.NAV_DELAY)
    yaw_deg = p4 if command in (C.NAV_WAYPOINT, C.NAV_LOITER_UNLIM, C.NAV_LOITER_TIME, C.NAV_LAND,
                                C.NAV_TAKEOFF) else math.nan
    params = (p1, p2, p3, p4, x, y, z) if frame == FRAME_MISSION else (p1, p2, p3, p4)  # param5-7 = x, y, z
    return MissionItem(
        x=xyz[0], y=xyz[1], z=xyz[2], command=command,
        hold_time=max(p1, 0.0) if timed and math.isfinite(p1) else 0.0,
        acceptance_radius=p2 if command == C.NAV_WAYPOINT and math.isfinite(p2) and p2 > 0 else None,
        yaw=frames.yaw_ned_to_enu(math.radians(yaw_deg)) if math.isfinite(yaw_deg) else None,
        params=params, wire=(int(frame), p1, p2, p3, p4, x, y, z))  # type: ignore[arg-type]


def item_to_wire(item: MissionItem) -> Wire:
    """(frame, param1-4, x, y, z) for a download: as uploaded, or LOCAL_ENU for an item built in code."""
    if item.wire is not None:
        return item.wire
    p1 = item.hold_time
    p2 = item.acceptance_radius or 0.0
    p4 = math.degrees(frames.yaw_enu_to_ned(item.yaw)) if item.yaw is not None else math.nan
    return (FRAME_LOCAL_ENU, p1, p2, 0.0, p4, item.x, item.y, item.z)


def checked_items(items: Sequence[MissionItem]) -> Tuple[MissionItem, ...]:
    """Validated, normalised copies (finite numbers, known commands); MissionItemError on the first bad item, or
    MAV_MISSION_NO_SPACE for more than :data:`MAX_MISSION_ITEMS` items."""
    if isinstance(items, (str, bytes)) or not isinstance(items, Sequence):
        raise MissionItemError(MAV_MISSION_ERROR, f"mission must be a sequence of MissionItem, got "
                                                  f"{type(items).__name__}")
    if len(items) > MAX_MISSION_ITEMS:
        raise MissionItemError(MAV_MISSION_NO_SPACE, f"mission too long: {len(items)} items, PX4's mission storage "
                                                     f"holds at most {MAX_MISSION_ITEMS}")
    out = []
    for i, it in enumerate(items):
        if not isinstance(it, MissionItem):
            raise MissionItemError(MAV_MISSION_ERROR, f"item {i}: expected a MissionItem, got {type(it).__name__}")
        try:
            cmd = MissionCommand(int(it.command))
        except (TypeError, ValueError):
            raise MissionItemError(MAV_MISSION_UNSUPPORTED, f"item {i}: MAV_CMD {it.command!r} not supported") from None
        if cmd in (C.NAV_LOITER_TURNS, C.DO_SET_SERVO):
            raise MissionItemError(MAV_MISSION_UNSUPPORTED, f"item {i}: MAV_CMD {int(cmd)} ({cmd.name}) is not "
                                                            "supported by PX4 v1.14+")
        radius = 0.0 if it.acceptance_radius is None else it.acceptance_radius
        vals = (it.x, it.y, it.z, it.hold_time, radius)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
            raise MissionItemError(MAV_MISSION_INVALID, f"item {i}: x, y, z, hold_time and acceptance_radius must "
                                                        "be finite numbers")
        if math.sqrt(it.x * it.x + it.y * it.y + it.z * it.z) > MAX_POSITION_NORM:
            raise MissionItemError(MAV_MISSION_INVALID, f"item {i}: position further than {MAX_POSITION_NORM:g} m")
        if it.hold_time < 0.0 or radius < 0.0:
            raise MissionItemError(MAV_MISSION_INVALID, f"item {i}: hold_time and acceptance_radius must be >= 0")
        if it.yaw is not None and not (isinstance(it.yaw, (int, float)) and math.isfinite(it.yaw)):
            raise MissionItemError(MAV_MISSION_INVALID, f"item {i}: yaw must be finite or None")
        out.append(MissionItem(float(it.x), float(it.y), float(it.z), cmd, float(it.hold_time), float(radius),
                               None if it.yaw is None else wrap_pi(float(it.yaw)), tuple(it.params), it.wire))
    return tuple(out)


def infeasible_reason(items: Sequence[MissionItem]) -> Optional[str]:
    """Why PX4's feasibility checker would refuse to fly this mission on a multicopter (None: it flies)."""
    for i, it in enumerate(items):
        if it.command in VTOL_COMMANDS:
            return (f"mission rejected: item {i} (MAV_CMD {int(it.command)}) is a VTOL item but the vehicle is not "
                    "a VTOL")
    return None


class MissionHost(Protocol):
    """What the runner needs from the flight controller."""

    @property
    def landed(self) -> Optional[bool]: ...
    @property
    def rest_height(self) -> float: ...
    def get_param(self, name: str) -> float: ...
    def log(self, t: float, msg: str) -> None: ...
    def mission_item_reached(self, seq: int) -> None: ...
    def mission_rtl(self, t: float, why: str) -> None: ...
    def mission_set_home(self, position: Vec3, t: float) -> None: ...
    def camera_command(self, command: int, params: Sequence[float], t: float) -> str: ...
    def land_speed(self, z: float) -> float: ...


@dataclass
class MissionRunner:
    """AUTO.MISSION's state: current item, phase, targets, DO_JUMP counters and the mission's cruise speed."""

    items: Tuple[MissionItem, ...] = ()
    seq: int = -1
    reached: int = -1
    phase: str = "done"  # start, takeoff, pre_takeoff, goto, hold, land, done
    target: Vec3 = (0.0, 0.0, 0.0)
    hold_until: float = 0.0
    yaw: Optional[float] = None
    cruise_speed: Optional[float] = None  # m/s from DO_CHANGE_SPEED; None = MPC_XY_CRUISE
    jumps: Dict[int, int] = field(default_factory=dict)  # DO_JUMP item index -> jumps done

    def load(self, items: Tuple[MissionItem, ...]) -> None:
        """A new mission (or a restart of this one): execution starts at item 0."""
        self.items = items
        self.seq = 0 if items else -1
        self.reached = -1
        self.phase = "start"
        self.jumps = {}
        self.cruise_speed = None

    def restart_if_finished(self) -> None:
        """Entering AUTO.MISSION after the mission ended starts it again from the first item."""
        if self.phase == "done" and self.seq >= len(self.items) - 1 and self.items:
            self.seq = 0
            self.jumps = {}

    def engage(self, t: float, position: Vec3, host: MissionHost) -> None:
        """The mode was (re)entered: set up the current item."""
        if self.seq < 0 and self.items:
            self.seq = 0
        self.yaw = None
        self.start_item(t, position, host)

    def mark_reached(self, t: float, host: MissionHost, note: str = "") -> None:
        """Report the current item as reached once (mavros mission/reached, MISSION_ITEM_REACHED)."""
        if self.reached != self.seq:
            self.reached = self.seq
            host.log(t, f"mission item {self.seq} reached" + (f", {note}" if note else ""))
            host.mission_item_reached(self.seq)

    def on_landed(self, t: float, host: MissionHost) -> None:
        if self.phase == "land":
            self.mark_reached(t, host, "landed; mission finished")
            self.phase = "done"

    def start_item(self, t: float, position: Vec3, host: MissionHost) -> None:
        """Set up the phase for item seq; instantaneous (DO) items run and advance at once."""
        for _ in range(len(self.items) + MAX_JUMPS_PER_STEP):
            if not self.items or self.seq < 0:
                self.phase = "done"
                return
            if self.seq >= len(self.items):
                self.seq = len(self.items) - 1
                self.phase = "done"
                return
            it = self.items[self.seq]
            if it.command in FLOWN_POSITION_COMMANDS or it.command in (C.NAV_RETURN_TO_LAUNCH, C.NAV_DELAY):
                self._start_flown_item(t, it, position, host)
                return
            if not self._run_do_item(t, it, position, host):
                return
        host.log(t, "mission: too many DO_JUMPs in a row; holding")
        self.phase = "done"

    def _start_flown_item(self, t: float, it: MissionItem, position: Vec3, host: MissionHost) -> None:
        px, py, pz = position
        cmd = it.command
        if it.yaw is not None:
            self.yaw = it.yaw
        if cmd == C.NAV_RETURN_TO_LAUNCH:
            self.mark_reached(t, host, "return to launch")
            self.phase = "done"
            host.mission_rtl(t, f"mission item {self.seq}: return to launch")
        elif cmd == C.NAV_DELAY:  # hold where the mission is (the last target), or here when it starts with one
            if self.phase not in ("goto", "hold", "takeoff", "pre_takeoff"):
                self.target = position
            self.phase = "hold"
            self.hold_until = t + it.hold_time
            host.log(t, f"mission item {self.seq}: delay {it.hold_time:g} s")
        elif cmd == C.NAV_TAKEOFF:
            self.phase = "takeoff"
            self.target = (px, py, it.z)
        elif host.landed and cmd == C.NAV_LAND:
            self.advance(t, position, host)
        elif host.landed:
            # PX4 inserts a vertical takeoff when a mission starts on the ground.
            tz = max(it.z, pz - host.rest_height + float(host.get_param("MIS_TAKEOFF_ALT")))
            self.phase = "pre_takeoff"
            self.target = (px, py, tz)
        else:
            self.phase = "goto"
            self.target = (it.x, it.y, pz) if cmd == C.NAV_LAND else (it.x, it.y, it.z)

    def _run_do_item(self, t: float, it: MissionItem, position: Vec3, host: MissionHost) -> bool:
        """Execute an instantaneous item; True to go on with the next item (seq already moved)."""
        cmd, p = it.command, it.params
        if cmd == C.DO_JUMP:
            target, repeat = int(p[0]), int(p[1]) if math.isfinite(p[1]) else 0
            done = self.jumps.get(self.seq, 0)
            if 0 <= target < len(self.items) and (done < repeat or repeat < 0):
                self.jumps[self.seq] = done + 1
                host.log(t, f"mission item {self.seq}: DO_JUMP to {target} ({done + 1}/{repeat})")
                self.mark_reached(t, host)
                self.seq = target
                return True
            note = f"DO_JUMP target {target} out of range" if not 0 <= target < len(self.items) else "jumps done"
            self.mark_reached(t, host, note)
        elif cmd == C.DO_CHANGE_SPEED:
            self.cruise_speed = p[1] if math.isfinite(p[1]) and p[1] > 0.0 else None
            self.mark_reached(t, host, f"cruise speed {self.cruise_speed or 'default'}")
        elif cmd == C.DO_SET_HOME:
            use_current = math.isfinite(p[0]) and p[0] >= 0.5
            host.mission_set_home(position if use_current else (it.x, it.y, it.z), t)
            self.mark_reached(t, host, "home set")
        elif cmd in CAMERA_COMMANDS:
            self.mark_reached(t, host, host.camera_command(int(cmd), p, t))
        else:
            self.mark_reached(t, host, f"{C(cmd).name} accepted, no effect in this simulator")
        if self.seq + 1 >= len(self.items):
            if self.phase in ("start", "done"):
                self.target = position  # a mission of DO items only: hold here
            self.phase = "done"
            host.log(t, "mission finished, holding at the last item")
            return False
        self.seq += 1
        return True

    def advance(self, t: float, position: Vec3, host: MissionHost) -> None:
        """The current item is done: report it and start the next one (or hold at the end)."""
        self.mark_reached(t, host)
        if self.seq + 1 >= len(self.items):
            self.phase = "done"
            self.target = position if host.landed else self.target
            host.log(t, "mission finished, holding at the last item")
            return
        self.seq += 1
        self.start_item(t, position, host)

    def targets(self, t: float, st: VehicleState, tg: Targets, armed: bool, landed: Optional[bool],
                p: Mapping[str, float], host: MissionHost) -> None:
        """AUTO.MISSION's targets for the position controller this step; advances through the items."""
        m = self
        px, py, pz = st.position
        if m.yaw is not None:
            tg.yaw = m.yaw
        if not armed:
            tg.tp = (px, py, pz)
            return
        phase, tgt = m.phase, m.target
        alt_rad = float(p["NAV_MC_ALT_RAD"])
        if phase in ("takeoff", "pre_takeoff"):
            tg.tp = tgt
            tg.lim_up = float(p["MPC_TKO_SPEED"])
            if not landed and abs(pz - tgt[2]) < alt_rad:
                if phase == "takeoff":
                    m.advance(t, st.position, host)
                else:
                    it = m.items[m.seq]
                    m.phase = "goto"
                    m.target = (it.x, it.y, it.z)
        elif phase == "goto":
            tg.tp = tgt
            self._goto(t, st, m.items[m.seq], alt_rad, p, host)
        elif phase == "hold":
            tg.tp = tgt
            if t >= m.hold_until:
                m.advance(t, st.position, host)
        elif phase == "land":
            tg.tp = (tgt[0], tgt[1], None)
            tg.tv = (0.0, 0.0, -host.land_speed(pz))
        else:  # done (or not started): hold the last target
            tg.tp = tgt if not landed else (px, py, pz)

    def _goto(self, t: float, st: VehicleState, it: MissionItem, alt_rad: float, p: Mapping[str, float],
              host: MissionHost) -> None:
        """Flying to a position item: on arrival land, loiter, hold or go on (PX4's acceptance rules)."""
        m = self
        px, py, pz = st.position
        tgt = m.target
        radius = it.acceptance_radius if it.acceptance_radius else float(p["NAV_ACC_RAD"])
        if it.command == MissionCommand.NAV_LAND:
            radius = min(radius, LAND_ACCEPT_RADIUS)  # descend on top of the landing point, like RTL
        if math.hypot(tgt[0] - px, tgt[1] - py) >= radius or abs(tgt[2] - pz) >= alt_rad:
            return
        cmd = it.command
        if cmd == MissionCommand.NAV_LAND:
            m.phase = "land"
            host.log(t, f"mission item {m.seq}: landing")
        elif cmd == MissionCommand.NAV_LOITER_UNLIM:
            m.mark_reached(t, host, "loitering")
            m.phase = "hold"
            m.hold_until = math.inf
        elif it.hold_time > 0.0:
            m.mark_reached(t, host, f"holding {it.hold_time:g} s")
            m.phase = "hold"
            m.hold_until = t + it.hold_time
        else:
            m.advance(t, st.position, host)
