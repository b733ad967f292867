"""MAV_CMD handling shared by the mavros side (SimNode's cmd/command service) and the MAVLink endpoint.

One function, one set of rules, one flight controller: whichever side sends MAV_CMD_COMPONENT_ARM_DISARM,
MAV_CMD_DO_SET_MODE, NAV_TAKEOFF, NAV_LAND or NAV_RETURN_TO_LAUNCH gets the same answer. No ROS in here.

The caller holds the lock that guards the simulator (SimNode.lock) around :func:`execute_command_long`.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple

from uav_sim_bridge import px4_modes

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
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_REQUEST_MESSAGE = 512
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520


def takeoff_altitude(sim, amsl: float) -> Optional[float]:
    """NAV_TAKEOFF / CommandTOL altitude is AMSL (as mavros/PX4); 0 or NaN means MIS_TAKEOFF_ALT (None)."""
    if amsl is None or not math.isfinite(amsl) or amsl == 0.0:
        return None
    return amsl - sim.config.home_geodetic[2]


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
        mode = px4_modes.main_sub_to_mode(int(p2), int(p3))
        if mode is None:
            return MAV_RESULT_DENIED, f"unknown PX4 mode main={int(p2)} sub={int(p3)}"
        ok, reason = fc.set_mode(mode, t)
    elif command == MAV_CMD_NAV_TAKEOFF:  # param7 altitude AMSL
        ok, reason = fc.takeoff(t, takeoff_altitude(sim, p[6]))
    elif command == MAV_CMD_NAV_LAND:
        ok, reason = fc.land(t)
    elif command == MAV_CMD_NAV_RETURN_TO_LAUNCH:
        ok, reason = fc.return_to_launch(t)
    elif command in (MAV_CMD_SET_MESSAGE_INTERVAL, MAV_CMD_REQUEST_MESSAGE, MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
        return MAV_RESULT_ACCEPTED, "accepted"
    else:
        return MAV_RESULT_UNSUPPORTED, f"MAV_CMD {command} is not supported by this simulator"
    return (MAV_RESULT_ACCEPTED if ok else MAV_RESULT_DENIED), reason
