"""PX4's flight modes: the ones the simulated FCU flies, their rules, and their MAVLink encoding.

PX4 packs its mode into HEARTBEAT.custom_mode as ``main_mode << 16 | sub_mode << 24`` and signals it with
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED in base_mode. The numbers below are PX4's public px4_custom_mode values.
"""
from __future__ import annotations

from enum import Enum, IntEnum
from typing import Dict, Optional, Tuple

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_STABILIZE_ENABLED = 16
MAV_MODE_FLAG_AUTO_ENABLED = 4
MAV_MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_STATE_UNINIT, MAV_STATE_STANDBY, MAV_STATE_ACTIVE, MAV_STATE_CRITICAL, MAV_STATE_FLIGHT_TERMINATION = 0, 3, 4, 5, 7
_MANUAL_INPUT_MODES = frozenset({"MANUAL", "ALTCTL", "POSCTL", "ACRO", "STABILIZED", "RATTITUDE"})

# PX4 main modes
MAIN_MANUAL = 1
MAIN_ALTCTL = 2
MAIN_POSCTL = 3
MAIN_AUTO = 4
MAIN_ACRO = 5
MAIN_OFFBOARD = 6
MAIN_STABILIZED = 7

# PX4 AUTO sub modes
SUB_AUTO_READY = 1
SUB_AUTO_TAKEOFF = 2
SUB_AUTO_LOITER = 3
SUB_AUTO_MISSION = 4
SUB_AUTO_RTL = 5
SUB_AUTO_LAND = 6

_MODE_TO_PAIR: Dict[str, Tuple[int, int]] = {
    "MANUAL": (MAIN_MANUAL, 0),
    "ALTCTL": (MAIN_ALTCTL, 0),
    "POSCTL": (MAIN_POSCTL, 0),
    "ACRO": (MAIN_ACRO, 0),
    "OFFBOARD": (MAIN_OFFBOARD, 0),
    "STABILIZED": (MAIN_STABILIZED, 0),
    "AUTO.READY": (MAIN_AUTO, SUB_AUTO_READY),
    "AUTO.TAKEOFF": (MAIN_AUTO, SUB_AUTO_TAKEOFF),
    "AUTO.LOITER": (MAIN_AUTO, SUB_AUTO_LOITER),
    "AUTO.MISSION": (MAIN_AUTO, SUB_AUTO_MISSION),
    "AUTO.RTL": (MAIN_AUTO, SUB_AUTO_RTL),
    "AUTO.LAND": (MAIN_AUTO, SUB_AUTO_LAND),
}
_PAIR_TO_MODE: Dict[Tuple[int, int], str] = {v: k for k, v in _MODE_TO_PAIR.items()}


def base_mode(mode: str, armed: bool, attitude_controlled: bool = True) -> int:
    """HEARTBEAT.base_mode as PX4 v1.16 builds it from the control mode (streams/HEARTBEAT.hpp with
    ModeUtil/control_mode.cpp): custom mode always, armed, manual input for the stick modes, stabilize where the
    attitude is controlled, auto + guided + stabilize for the AUTO modes only. OFFBOARD is neither auto nor guided;
    it is stabilized unless it only has body-rate setpoints or none yet (``attitude_controlled`` False).
    mavros's State.guided / manual_input read these bits."""
    flags = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if armed:
        flags |= MAV_MODE_FLAG_SAFETY_ARMED
    if mode in _MANUAL_INPUT_MODES:
        flags |= MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if mode not in ("ACRO", "OFFBOARD") or (mode == "OFFBOARD" and attitude_controlled):
        flags |= MAV_MODE_FLAG_STABILIZE_ENABLED
    if mode.startswith("AUTO"):
        flags |= MAV_MODE_FLAG_AUTO_ENABLED | MAV_MODE_FLAG_GUIDED_ENABLED
    return flags


def system_status(armed: bool, failsafe: bool, preflight_ok: bool) -> int:
    """HEARTBEAT.system_status as PX4 v1.16 sends it (streams/HEARTBEAT.hpp): armed, CRITICAL in a failsafe and
    ACTIVE otherwise; disarmed, STANDBY when arming would pass its checks and UNINIT when not."""
    if armed:
        return MAV_STATE_CRITICAL if failsafe else MAV_STATE_ACTIVE
    return MAV_STATE_STANDBY if preflight_ok else MAV_STATE_UNINIT


def mode_to_custom(mode: str) -> int:
    """HEARTBEAT.custom_mode for a PX4 mode string; KeyError for an unknown string."""
    main, sub = _MODE_TO_PAIR[mode]
    return (main << 16) | (sub << 24)


def custom_to_mode(custom_mode: int) -> Optional[str]:
    """PX4 mode string for a HEARTBEAT.custom_mode value, or None if it names no known mode."""
    main = (int(custom_mode) >> 16) & 0xFF
    sub = (int(custom_mode) >> 24) & 0xFF
    return _PAIR_TO_MODE.get((main, sub)) or (_PAIR_TO_MODE.get((main, 0)) if main != MAIN_AUTO else None)


def main_sub_to_mode(main: int, sub: int) -> Optional[str]:
    """PX4 mode string for MAV_CMD_DO_SET_MODE's (param2 main, param3 sub), or None if unknown."""
    main, sub = int(main), int(sub)
    if main != MAIN_AUTO:
        sub = 0
    return _PAIR_TO_MODE.get((main, sub))


class FlightMode(str, Enum):
    """PX4 custom modes this simulator implements, spelled as mavros's SetMode custom_mode strings."""

    OFFBOARD = "OFFBOARD"
    AUTO_LOITER = "AUTO.LOITER"
    AUTO_RTL = "AUTO.RTL"
    AUTO_LAND = "AUTO.LAND"
    AUTO_TAKEOFF = "AUTO.TAKEOFF"
    AUTO_MISSION = "AUTO.MISSION"
    POSCTL = "POSCTL"
    ALTCTL = "ALTCTL"


MAVROS_ONLY_MODES = ("RATTITUDE", "AUTO.RTGS", "AUTO.FOLLOW_TARGET", "AUTO.PRECLAND")  # mavros's names, no pair here
# PX4 modes mavros knows but this simulator does not fly (no RC attitude modes).
UNSUPPORTED_PX4_MODES: Tuple[str, ...] = (
    "MANUAL", "ACRO", "STABILIZED", "RATTITUDE", "AUTO.RTGS", "AUTO.READY",
    "AUTO.FOLLOW_TARGET", "AUTO.PRECLAND",
)

def mavros_mode_string(custom_mode: str) -> Optional[str]:
    """What mavros's set_mode sends for a custom_mode string (its cmode_from_str for PX4): a PX4 mode name
    (case-insensitive) as that name, a number as the mode it encodes ("" if it encodes none we know); None when
    mavros can parse neither and sends nothing (mode_sent false)."""
    name = custom_mode.strip().upper()
    if name in _MODE_TO_PAIR or name in MAVROS_ONLY_MODES:
        return name
    try:
        value = int(name, 0)
    except ValueError:
        return None
    return custom_to_mode(value) or ""


# Modes that never allow arming (mode_requirements.cpp prevent_arming); after disarming PX4 goes back to the last
# mode that allows it.
PREVENTS_ARMING = frozenset({FlightMode.AUTO_RTL, FlightMode.AUTO_LAND})
MANUAL_MODES = frozenset({FlightMode.POSCTL, FlightMode.ALTCTL})  # need manual control to arm or to switch to
# PX4's mode names in its messages ("Switching to Offboard is currently not available"; mode_util nav_state_names)
PX4_MODE_NAMES = {FlightMode.OFFBOARD: "Offboard", FlightMode.AUTO_LOITER: "Hold", FlightMode.AUTO_RTL: "Return",
                  FlightMode.AUTO_LAND: "Land", FlightMode.AUTO_TAKEOFF: "Takeoff", FlightMode.AUTO_MISSION: "Mission",
                  FlightMode.POSCTL: "Position", FlightMode.ALTCTL: "Altitude"}


class LandedState(IntEnum):
    """mavros_msgs/ExtendedState landed_state values."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4
