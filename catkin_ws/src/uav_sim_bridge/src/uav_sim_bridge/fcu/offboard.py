"""The offboard input as PX4 keeps it: the newest setpoint of either kind, when it came, and its resolved targets.

PX4's offboard check asks only for a setpoint within COM_OF_LOSS_T; a position/velocity/acceleration setpoint is
resolved into map-frame targets once, when it arrives (a BODY_NED one with the pose at that moment), an attitude
setpoint goes to the attitude and rate loops as it is. Frames: map ENU, base_link FLU.
"""
from __future__ import annotations

import math
from collections import deque
from typing import Deque, Optional, Tuple

from uav_common.frames import rotate, yaw_of
from ..vehicle import VehicleState
from .setpoints import AttitudeSetpoint, OptVec3, Setpoint, SetpointError, SetpointFrame, validate_setpoint


class OffboardInput:
    """The offboard stream and the targets resolved from its newest position-kind setpoint."""

    def __init__(self) -> None:
        self.times: Deque[float] = deque(maxlen=2)  # sim time of the newest setpoints of either kind
        self.last: Optional[Setpoint] = None
        self.attitude: Optional[AttitudeSetpoint] = None  # set while the newest setpoint is an attitude one
        self.pending = False  # a setpoint arrived before the first vehicle state: resolve it then
        self.last_error = ""
        self.tp: OptVec3 = (None, None, None)
        self.tv: OptVec3 = (None, None, None)
        self.ta: OptVec3 = (None, None, None)
        self.yaw: Optional[float] = None
        self.yawrate = 0.0
        self.valid = False

    @property
    def last_time(self) -> Optional[float]:
        return self.times[-1] if self.times else None

    def check(self, setpoint) -> Tuple[Optional[Setpoint], str]:
        """(validated setpoint, "") or (None, reason) for a position-kind setpoint."""
        try:
            if not isinstance(setpoint, Setpoint):
                raise SetpointError(f"expected a Setpoint, got {type(setpoint).__name__}")
            return validate_setpoint(setpoint), ""
        except SetpointError as e:
            return None, str(e)

    def accept(self, sp: Setpoint, t: float) -> bool:
        """Record a validated position-kind setpoint; True when it ends attitude control."""
        self.last_error = ""
        self.times.append(t)
        self.last = sp
        was_attitude = self.attitude is not None
        self.attitude = None
        return was_attitude

    def accept_attitude(self, sp: AttitudeSetpoint, t: float) -> None:
        self.times.append(t)
        self.attitude = sp

    def resolve(self, sp: Setpoint, st: VehicleState) -> bool:
        """Turn a setpoint into map-frame targets using the state at reception (PX4 semantics); True when the
        heading turns from held to integrated (the caller restarts its yaw setpoint at the heading)."""
        self.pending = False
        px, py, pz = st.position
        yaw = yaw_of(st.orientation)
        body = sp.frame is SetpointFrame.BODY
        c = math.cos(yaw)
        s = math.sin(yaw)

        def level(v: OptVec3) -> OptVec3:
            """A body velocity turned by the heading only (PX4 rotates BODY_NED velocities by the yaw)."""
            if not body or v[0] is None or v[1] is None:
                return v
            return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])

        tpx, tpy, tpz = sp.position if sp.position is not None else (None, None, None)
        tvx, tvy, tvz = level(sp.velocity) if sp.velocity is not None else (None, None, None)
        tax = tay = taz = None
        if sp.acceleration is not None:  # PX4 turns a BODY_NED acceleration by the full attitude
            tax, tay, taz = rotate(st.orientation, sp.acceleration) if body else sp.acceleration

        # Axes the setpoint leaves free hold their position (the previous target, else the current one).
        prev = self.tp if self.valid else (None, None, None)
        if tpx is None and tvx is None and tax is None:
            tpx, tpy = (prev[0], prev[1]) if prev[0] is not None else (px, py)
        if tpz is None and tvz is None and taz is None:
            tpz = prev[2] if prev[2] is not None else pz
        if sp.yaw is not None:
            tyaw: Optional[float] = sp.yaw
        elif sp.yaw_rate is not None:
            tyaw = None  # integrate the yaw rate
        else:
            tyaw = self.yaw if (self.valid and self.yaw is not None) else yaw
        restart_yaw = False
        if tyaw is None and self.yaw is not None:
            restart_yaw = True  # start integrating from the current heading
        self.tp = (tpx, tpy, tpz)
        self.tv = (tvx, tvy, tvz)
        self.ta = (tax, tay, taz)
        self.yaw = tyaw
        self.yawrate = sp.yaw_rate if sp.yaw_rate is not None else 0.0
        self.valid = True
        return restart_yaw
