"""MAV_CMD handling shared by the mavros side (SimNode's cmd/command service) and the MAVLink endpoint.

One function, one set of rules, one flight controller: whichever side sends a command (arming, DO_SET_MODE,
NAV_TAKEOFF, NAV_LAND, NAV_RETURN_TO_LAUNCH, DO_REPOSITION, DO_CHANGE_SPEED, DO_SET_HOME, the camera commands)
gets the same answer. Positions are geodetic degrees with altitudes AMSL (COMMAND_INT callers convert their
frame first), as PX4 takes them. No ROS in here.

The caller holds the lock that guards the simulator (SimNode.lock) around :func:`execute_command_long`.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple

from uav_common import frames
from uav_sim_bridge.fcu import camera_trigger, modes

MAV_RESULT_ACCEPTED = 0
MAV_RESULT_TEMPORARILY_REJECTED = 1
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3
MAV_RESULT_FAILED = 4
FORCE_DISARM_MAGIC = 21196.0  # MAV_CMD_COMPONENT_ARM_DISARM param2: arm/disarm whatever the checks say

MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_DO_SET_HOME = 179
MAV_CMD_DO_REPOSITION = 192
MAV_DO_REPOSITION_FLAGS_CHANGE_MODE = 1
DO_TRIGGER_CONTROL = camera_trigger.DO_TRIGGER_CONTROL
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_REQUEST_MESSAGE = 512
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520


def takeoff_altitude(sim, amsl: float) -> Optional[float]:
    """NAV_TAKEOFF / CommandTOL altitude (AMSL, as mavros and PX4 take it) as a map z; NaN (or None) means
    MIS_TAKEOFF_ALT above the vehicle (None). 0 is 0 m AMSL, as on PX4: below the vehicle, so no climb."""
    if amsl is None or not math.isfinite(amsl):
        return None
    return amsl - sim.origin_geodetic[2]


def result_of(ok: bool, reason: str) -> int:
    """The MAV_RESULT of a flight-controller answer: refusals caused by the vehicle's state are
    TEMPORARILY_REJECTED (as PX4's commander answers them), bad requests DENIED."""
    if ok:
        return MAV_RESULT_ACCEPTED
    return MAV_RESULT_TEMPORARILY_REJECTED if getattr(reason, "temporary", False) else MAV_RESULT_DENIED


def execute_command_long(sim, command: int, params: Sequence[float]) -> Tuple[int, str]:
    """Run one MAV_CMD on the simulator's flight controller; returns (MAV_RESULT, reason).

    params are COMMAND_LONG's param1..param7 (NaN = unset, as MAVLink SDKs send them). SET_MESSAGE_INTERVAL,
    REQUEST_MESSAGE and REQUEST_AUTOPILOT_CAPABILITIES are accepted here without effect (the MAVLink endpoint
    answers them itself before it gets here); anything else is MAV_RESULT_UNSUPPORTED.
    """
    fc, t = sim.fc, sim.time
    p = [float(v) for v in params] + [math.nan] * (7 - len(params))
    p1, p2, p3 = p[0], p[1], p[2]
    if command == MAV_CMD_COMPONENT_ARM_DISARM:
        force = abs(p2 - FORCE_DISARM_MAGIC) < 0.5
        ok, reason = fc.arm(t, force=force) if p1 > 0.5 else fc.disarm(t, force=force)
    elif command == MAV_CMD_DO_SET_MODE:
        if not (math.isfinite(p2) and math.isfinite(p3)):
            return MAV_RESULT_DENIED, (f"DO_SET_MODE needs a PX4 main mode (param2) and sub mode (param3), "
                                       f"got {p2}, {p3}")
        mode = modes.main_sub_to_mode(int(p2), int(p3))
        if mode is None:
            return MAV_RESULT_DENIED, f"unknown PX4 mode main={int(p2)} sub={int(p3)}"
        ok, reason = fc.set_mode(mode, t)
    elif command == MAV_CMD_NAV_TAKEOFF:  # param7 altitude AMSL
        ok, reason = fc.takeoff(t, takeoff_altitude(sim, p[6]))
    elif command == MAV_CMD_NAV_LAND:
        ok, reason = fc.land(t)
    elif command == MAV_CMD_NAV_RETURN_TO_LAUNCH:
        ok, reason = fc.return_to_launch(t)
    elif command == MAV_CMD_DO_REPOSITION:
        return _reposition(sim, p)
    elif command == MAV_CMD_DO_CHANGE_SPEED:
        ok, reason = fc.set_cruise_speed(p2 if math.isfinite(p2) else None, t)
    elif command == MAV_CMD_DO_SET_HOME:
        ok, reason = _set_home(sim, p)
    elif command in camera_trigger.COMMANDS:
        return MAV_RESULT_ACCEPTED, fc.camera.command(command, p, t)
    elif command in (MAV_CMD_SET_MESSAGE_INTERVAL, MAV_CMD_REQUEST_MESSAGE, MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
        return MAV_RESULT_ACCEPTED, "accepted"
    else:
        return MAV_RESULT_UNSUPPORTED, f"MAV_CMD {command} is not supported by this simulator"
    return result_of(ok, reason), reason


def _local(sim, lat: float, lon: float, alt_amsl: float) -> Tuple[Optional[float], Optional[float], Optional[float]]:
    """Geodetic (NaN = keep that part) -> map ENU, None where NaN."""
    lat0, lon0, alt0 = sim.origin_geodetic
    xy_given = math.isfinite(lat) and math.isfinite(lon)
    e, n, _ = frames.enu_from_geodetic(lat, lon, alt0, lat0, lon0, alt0) if xy_given else (None, None, None)
    return e, n, (alt_amsl - alt0) if math.isfinite(alt_amsl) else None


def _reposition(sim, p: Sequence[float]) -> Tuple[int, str]:
    """DO_REPOSITION (a GCS "go to"): param1 ground speed (-1 keep), param2 flags, param4 yaw deg, 5-7 position."""
    fc, t = sim.fc, sim.time
    flags = int(p[1]) if math.isfinite(p[1]) else 0
    if not flags & MAV_DO_REPOSITION_FLAGS_CHANGE_MODE and fc.mode != "AUTO.LOITER":
        return MAV_RESULT_DENIED, "DO_REPOSITION without MAV_DO_REPOSITION_FLAGS_CHANGE_MODE needs AUTO.LOITER"
    yaw = frames.yaw_ned_to_enu(math.radians(p[3])) if math.isfinite(p[3]) else None
    ok, reason = fc.reposition(_local(sim, p[4], p[5], p[6]), yaw, t)
    if ok and math.isfinite(p[0]) and p[0] > 0.0:
        fc.set_cruise_speed(p[0], t)
    return result_of(ok, reason), reason


def _set_home(sim, p: Sequence[float]) -> Tuple[bool, str]:
    """DO_SET_HOME: param1 = 1 uses the current position, else params 5-7 (lat, lon, alt AMSL)."""
    if math.isfinite(p[0]) and p[0] >= 0.5:
        return sim.fc.set_home(sim.estimated_state().position)
    x, y, z = _local(sim, p[4], p[5], p[6])
    if x is None or z is None:
        return False, "DO_SET_HOME needs latitude, longitude and altitude (or param1 = 1 for here)"
    return sim.fc.set_home((x, y, z))


def command_int_params(sim, frame: int, params: Sequence[float], x: int, y: int, z: float) -> Tuple[float, ...]:
    """COMMAND_INT's (frame, param1-4, x, y, z) -> COMMAND_LONG's param1-7: degrees for the global frames (x, y
    are 1e7-scaled there) and altitudes AMSL, which is how execute_command_long takes positions."""
    zf = float(z)
    if frame in frames.GLOBAL_RELATIVE_FRAMES and math.isfinite(zf):
        zf += sim.origin_geodetic[2]
    if frame in frames.GLOBAL_AMSL_FRAMES or frame in frames.GLOBAL_RELATIVE_FRAMES:
        xf, yf = x / 1e7, y / 1e7
    else:
        xf, yf = float(x), float(y)
    return tuple(float(v) for v in params) + (xf, yf, zf)
