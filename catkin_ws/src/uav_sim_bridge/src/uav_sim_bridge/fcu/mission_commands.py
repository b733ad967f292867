"""The mission half of the flight controller: the mission commands and what the mission runner asks of it.

FlightController inherits from :class:`MissionCommands`; the mission itself (items, current item, phases) is the
controller's :class:`~uav_sim_bridge.fcu.mission.MissionRunner`. Every item reached is logged with a serial
number, so that the mavros side and the MAVLink side each report every one, also several reached in one step.
"""
from __future__ import annotations

import math
from typing import List, Optional, Sequence, Tuple

from uav_common.frames import Vec3
from .mission import MissionItem, MissionItemError, checked_items
from .modes import FlightMode


class MissionCommands:
    """Mission upload / current item / clear, the mission's properties, and the MissionHost callbacks."""

    @property
    def mission_seq(self) -> int:
        """Index of the current mission item, -1 without a mission."""
        return self._mis.seq

    @property
    def mission_reached(self) -> int:
        """Index of the last mission item reached, -1 if none yet."""
        return self._mis.reached

    @property
    def mission_items(self) -> Tuple[MissionItem, ...]:
        """The uploaded mission (validated copies, map ENU)."""
        return self._mis.items

    def upload_mission(self, items: Sequence[MissionItem]) -> Tuple[bool, str]:
        """Replace the mission; execution (re)starts at item 0. (False, reason) for an item PX4 refuses."""
        try:
            checked = checked_items(items)
        except MissionItemError as exc:
            return False, str(exc)
        self._mis.load(checked)
        self.mission_version += 1
        if self._mode is FlightMode.AUTO_MISSION:
            if checked:
                self._mode_init = True
                self._next_outer = -math.inf
            else:
                self._enter_mode(FlightMode.AUTO_LOITER, self._t_prev or 0.0, "mission cleared")
        return True, f"mission with {len(checked)} items"

    def set_mission_current(self, seq: int, t: float) -> Tuple[bool, str]:
        """Make item seq the current one (MISSION_SET_CURRENT); 0 restarts the mission. A running AUTO.MISSION
        flies to it at once."""
        items = self._mis.items
        if not items:
            return self._refuse(t, "mission set current", "no mission uploaded")
        if not 0 <= seq < len(items):
            return self._refuse(t, "mission set current", f"item {seq} out of range 0..{len(items) - 1}")
        if seq == 0:
            self._mis.load(items)
        else:
            self._mis.seq, self._mis.phase = seq, "start"
        if self._mode is FlightMode.AUTO_MISSION:
            self._mode_init = True
            self._next_outer = -math.inf
        self._log(t, f"mission item {seq} is current")
        return True, f"mission item {seq} is current"

    def clear_mission(self) -> Tuple[bool, str]:
        """Delete the mission (an active AUTO.MISSION falls back to AUTO.LOITER)."""
        self.upload_mission(())
        self._mis.phase = "done"
        return True, "mission cleared"

    @property
    def landed(self) -> Optional[bool]:
        """Land detector state (None until the first update)."""
        return self.ld.landed

    @property
    def rest_height(self) -> float:
        return self._vp.rest_height

    def log(self, t: float, msg: str) -> None:
        self._log(t, msg)

    def mission_item_reached(self, seq: int) -> None:
        self._reached_serial += 1
        self._reached_log.append((self._reached_serial, seq))

    def reached_since(self, cursor: int) -> Tuple[int, List[int]]:
        """Mission items reached after `cursor` (a serial number; 0 = since boot), and the new cursor. Several
        items can be reached in one step (DO items); each consumer (mavros side, MAVLink) keeps its own cursor."""
        items = [seq for serial, seq in self._reached_log if serial > cursor]
        return self._reached_serial, items

    def mission_rtl(self, t: float, why: str) -> None:
        self._enter_mode(FlightMode.AUTO_RTL, t, why)

    def mission_set_home(self, position: Vec3, t: float) -> None:
        ok, reason = self.set_home(position)
        self._log(t, reason)

    def camera_command(self, command: int, params: Sequence[float], t: float) -> str:
        return self.camera.command(command, params, t)
