"""PX4 commander's failsafe actions, as pure decisions: which mode a lost link leads to (None = cut the motors).

COM_OBL_RC_ACT (offboard loss): 0 Position, 1 Altitude, 2 Stabilized, 3 Return, 4 Land, 5 Hold, 6 Terminate,
7 Disarm. PX4's failsafe framework falls back from a mode that cannot run to the next one: without manual control
(no RC, no joystick) Position, Altitude and Stabilized all end in Hold, and without a home Return ends in Land.
NAV_RCL_ACT (manual-control loss): 1 Hold, 2 Return, 3 Land, 5 Terminate, 6 Disarm; other values keep the mode
with the sticks centred.
"""
from __future__ import annotations

from typing import Optional, Tuple

from .modes import FlightMode


def _rtl_or_land(mode: Optional[FlightMode], has_home: bool) -> Optional[FlightMode]:
    return FlightMode.AUTO_LAND if mode is FlightMode.AUTO_RTL and not has_home else mode


def offboard_loss_mode(act: int, manual_live: bool, has_home: bool) -> Optional[FlightMode]:
    """COM_OBL_RC_ACT -> the mode to switch to, None to cut the motors."""
    if act == 0:
        return FlightMode.POSCTL if manual_live else FlightMode.AUTO_LOITER
    if act in (1, 2):
        return FlightMode.ALTCTL if manual_live else FlightMode.AUTO_LOITER
    if act == 3:
        return _rtl_or_land(FlightMode.AUTO_RTL, has_home)
    if act == 4:
        return FlightMode.AUTO_LAND
    return None if act in (6, 7) else FlightMode.AUTO_LOITER


def manual_loss_action(act: int, mode: FlightMode, has_home: bool) -> Tuple[bool, Optional[FlightMode]]:
    """NAV_RCL_ACT -> (act at all, mode to switch to or None to cut the motors)."""
    if act in (5, 6):
        return True, None
    target = {1: FlightMode.AUTO_LOITER, 2: FlightMode.AUTO_RTL, 3: FlightMode.AUTO_LAND}.get(act, mode)
    if target is mode:
        return False, mode
    return True, _rtl_or_land(target, has_home)
