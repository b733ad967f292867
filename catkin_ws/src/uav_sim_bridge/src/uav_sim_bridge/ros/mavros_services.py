"""mavros's services of one vehicle: arming, set_mode, takeoff, land, command / command_int, home, camera
trigger, message interval and stream rate, and the mission (push, pull, clear, set_current).

A mixin of :class:`uav_sim_bridge.sim_node.SimNode` (see :mod:`uav_sim_bridge.ros` for why mixins). It has no
state of its own: it works on the FCU (``sim.fc``) under the node's lock and publishes on the telemetry mixin's
state and mission topics. MAV_CMD handling is shared with the MAVLink endpoint (uav_sim_bridge.fcu.commands).
"""
from __future__ import annotations

from typing import List, Optional, Tuple

import rospy
from mavros_msgs.msg import Waypoint, WaypointList
from mavros_msgs.srv import (CommandBool, CommandBoolResponse, CommandHome, CommandHomeResponse, CommandInt,
                             CommandIntResponse, CommandLong, CommandLongResponse, CommandTOL, CommandTOLResponse,
                             CommandTriggerControl, CommandTriggerControlResponse, MessageInterval,
                             MessageIntervalResponse, SetMode, SetModeResponse, StreamRate, StreamRateResponse,
                             WaypointClear, WaypointClearResponse, WaypointPull, WaypointPullResponse, WaypointPush,
                             WaypointPushResponse, WaypointSetCurrent, WaypointSetCurrentResponse)

from uav_sim_bridge.fcu import commands, mission, modes
from uav_sim_bridge.fcu.mission import MissionItemError


class MavrosServicesMixin:
    """The mavros services under ``<ns>/<mavros_ns>/``, in the order they are advertised."""

    def _serve_mavros(self) -> List[rospy.Service]:
        """Advertise this vehicle's mavros services, each handler as ``_at_gate`` runs it."""
        V = self._service
        return [
            V(self._n("cmd/arming"), CommandBool, self._srv_arming),
            V(self._n("cmd/command"), CommandLong, self._srv_command),
            V(self._n("cmd/takeoff"), CommandTOL, self._srv_takeoff),
            V(self._n("cmd/land"), CommandTOL, self._srv_land),
            V(self._n("set_mode"), SetMode, self._srv_set_mode),
            V(self._n("mission/push"), WaypointPush, self._srv_mission_push),
            V(self._n("mission/pull"), WaypointPull, self._srv_mission_pull),
            V(self._n("mission/clear"), WaypointClear, self._srv_mission_clear),
            V(self._n("mission/set_current"), WaypointSetCurrent, self._srv_mission_set_current),
            V(self._n("cmd/command_int"), CommandInt, self._srv_command_int),
            V(self._n("cmd/set_home"), CommandHome, self._srv_set_home),
            V(self._n("home_position/set"), CommandHome, self._srv_set_home),
            V(self._n("cmd/trigger_control"), CommandTriggerControl, self._srv_trigger_control),
            V(self._n("set_message_interval"), MessageInterval, self._srv_message_interval),
            V(self._n("set_stream_rate"), StreamRate, self._srv_stream_rate),
        ]

    def _log_result(self, what: str, ok: bool, reason: str) -> None:
        """A command's outcome, rate-limited per kind of request (its first word) and outcome."""
        kind = what.split(" ", 1)[0]
        if ok:
            self._info.log(f"{kind} ok", f"uav_sim_bridge: {what}: {reason or 'ok'}")
        else:
            self._warn.log(f"{kind} refused", f"uav_sim_bridge: {what} refused: {reason}")

    def _srv_arming(self, req) -> CommandBoolResponse:
        with self.lock:
            ok, reason = (self.sim.fc.arm(self.sim.time) if req.value else self.sim.fc.disarm(self.sim.time))
            self._publish_state(self.sim.time)
        self._log_result("arm" if req.value else "disarm", ok, reason)
        return CommandBoolResponse(success=ok, result=commands.result_of(ok, reason))

    def _srv_set_mode(self, req) -> SetModeResponse:
        """mavros's set_mode: mode_sent is True once the request is sent (any mode mavros can name for PX4),
        whatever the FCU then does; a client confirms the mode on mavros/state, as against real mavros."""
        mode = modes.mavros_mode_string(req.custom_mode) if req.custom_mode.strip() else ""
        if mode is None:
            self._warn.log("set_mode unknown", f"uav_sim_bridge: set_mode {req.custom_mode!r}: not a PX4 mode mavros "
                           "knows; nothing sent")
            return SetModeResponse(mode_sent=False)
        with self.lock:
            if not req.custom_mode.strip():
                ok, reason = False, f"base_mode {req.base_mode} without custom_mode is not supported"
            else:
                ok, reason = self.sim.fc.set_mode(mode or req.custom_mode, self.sim.time)
            self._publish_state(self.sim.time)  # PX4 announces a mode change with a HEARTBEAT at once
        self._log_result(f"set_mode {mode!r}", ok, reason)
        return SetModeResponse(mode_sent=True)

    def _takeoff_altitude(self, amsl: float) -> Optional[float]:
        """CommandTOL altitude is AMSL (as mavros/PX4); 0 or NaN means MIS_TAKEOFF_ALT."""
        return commands.takeoff_altitude(self.sim, amsl)

    def _srv_takeoff(self, req) -> CommandTOLResponse:
        with self.lock:
            ok, reason = self.sim.fc.takeoff(self.sim.time, self._takeoff_altitude(req.altitude))
            self._publish_state(self.sim.time)
        self._log_result("takeoff", ok, reason)
        return CommandTOLResponse(success=ok, result=commands.result_of(ok, reason))

    def _srv_land(self, req) -> CommandTOLResponse:
        with self.lock:
            ok, reason = self.sim.fc.land(self.sim.time)
            self._publish_state(self.sim.time)
        self._log_result("land", ok, reason)
        return CommandTOLResponse(success=ok, result=commands.result_of(ok, reason))

    def execute_command_long(self, command: int, params: Tuple[float, ...]) -> Tuple[int, str]:
        """MAV_CMD handling shared with the MAVLink endpoint (see uav_sim_bridge.fcu.commands): (MAV_RESULT, reason)."""
        return commands.execute_command_long(self.sim, command, params)

    def _srv_command(self, req) -> CommandLongResponse:
        params = (req.param1, req.param2, req.param3, req.param4, req.param5, req.param6, req.param7)
        with self.lock:
            result, reason = self.execute_command_long(int(req.command), params)
        self._log_result(f"command {req.command}", result == commands.MAV_RESULT_ACCEPTED, reason)
        return CommandLongResponse(success=result == commands.MAV_RESULT_ACCEPTED, result=result)

    def _waypoint_list(self) -> WaypointList:
        """The mission in force as mavros shows it: each item as it was uploaded (frame, params, coordinates)."""
        fc = self.sim.fc
        wps = []
        for i, item in enumerate(fc.mission_items):
            frame, p1, p2, p3, p4, x, y, z = mission.item_to_wire(item)
            wps.append(Waypoint(frame=frame, command=int(item.command), is_current=(i == fc.mission_seq),
                                autocontinue=True, param1=p1, param2=p2, param3=p3, param4=p4, x_lat=x, y_long=y,
                                z_alt=z))
        return WaypointList(current_seq=max(fc.mission_seq, 0), waypoints=wps)

    def _srv_mission_push(self, req) -> WaypointPushResponse:
        """mavros mission/push: the items converted off the lock (a long list must not stop the loop), then
        uploaded at once; more than PX4's mission storage holds is refused before any work (MAV_MISSION_NO_SPACE)."""
        total = int(req.start_index) + len(req.waypoints)
        if total > mission.MAX_MISSION_ITEMS:
            self._log_result(f"mission/push of {len(req.waypoints)} items", False,
                             f"{total} items, PX4's mission storage holds at most {mission.MAX_MISSION_ITEMS} "
                             f"(MAV_MISSION_RESULT {mission.MAV_MISSION_NO_SPACE})")
            return WaypointPushResponse(success=False, wp_transfered=0)
        with self.lock:
            fc = self.sim.fc
            kept: List = list(fc.mission_items[: req.start_index]) if req.start_index else []
            home = fc.home if fc.home is not None else (0.0, 0.0, 0.0)
            origin = self.sim.origin_geodetic
        try:
            items = kept + [self._push_item(i + req.start_index, wp, origin, home)
                            for i, wp in enumerate(req.waypoints)]
            with self.lock:
                ok, reason = self.sim.fc.upload_mission(items)
                if ok:
                    self.pub_waypoints.publish(self._waypoint_list())
        except MissionItemError as exc:
            ok, reason = False, f"{exc} (MAV_MISSION_RESULT {exc.result})"
        self._log_result(f"mission/push of {len(req.waypoints)} items", ok, reason)
        return WaypointPushResponse(success=ok, wp_transfered=len(req.waypoints) if ok else 0)

    @staticmethod
    def _push_item(index: int, wp, origin, home):
        """One mavros Waypoint as a mission item; MissionItemError naming its index."""
        wire = (int(wp.frame), wp.param1, wp.param2, wp.param3, wp.param4, wp.x_lat, wp.y_long, wp.z_alt)
        try:
            return mission.item_from_wire(wire, int(wp.command), origin, home)
        except MissionItemError as exc:
            raise MissionItemError(exc.result, f"item {index}: {exc}") from None

    def _srv_mission_pull(self, req) -> WaypointPullResponse:
        with self.lock:
            wl = self._waypoint_list()
        self.pub_waypoints.publish(wl)
        return WaypointPullResponse(success=True, wp_received=len(wl.waypoints))

    def _srv_mission_clear(self, req) -> WaypointClearResponse:
        with self.lock:
            self.sim.fc.clear_mission()
            wl = self._waypoint_list()
        self.pub_waypoints.publish(wl)
        return WaypointClearResponse(success=True)

    def _srv_mission_set_current(self, req) -> WaypointSetCurrentResponse:
        with self.lock:
            ok, reason = self.sim.fc.set_mission_current(int(req.wp_seq), self.sim.time)
            wl = self._waypoint_list()
        self._log_result(f"mission/set_current {req.wp_seq}", ok, reason)
        if ok:
            self.pub_waypoints.publish(wl)
        return WaypointSetCurrentResponse(success=ok)

    def _srv_command_int(self, req) -> CommandIntResponse:
        with self.lock:
            params = commands.command_int_params(self.sim, int(req.frame), (req.param1, req.param2, req.param3,
                                                                          req.param4), req.x, req.y, req.z)
            result, reason = self.execute_command_long(int(req.command), params)
        self._log_result(f"command_int {req.command}", result == commands.MAV_RESULT_ACCEPTED, reason)
        return CommandIntResponse(success=result == commands.MAV_RESULT_ACCEPTED)

    def _srv_set_home(self, req) -> CommandHomeResponse:
        params = (1.0 if req.current_gps else 0.0, 0.0, 0.0, req.yaw, req.latitude, req.longitude, req.altitude)
        with self.lock:
            result, reason = self.execute_command_long(commands.MAV_CMD_DO_SET_HOME, params)
        self._log_result("set home", result == commands.MAV_RESULT_ACCEPTED, reason)
        return CommandHomeResponse(success=result == commands.MAV_RESULT_ACCEPTED, result=result)

    def _srv_trigger_control(self, req) -> CommandTriggerControlResponse:
        params = (1.0 if req.trigger_enable else 0.0, 1.0 if req.sequence_reset else 0.0,
                  1.0 if req.trigger_pause else 0.0)
        with self.lock:
            result, reason = self.execute_command_long(commands.DO_TRIGGER_CONTROL, params)
        self._log_result("trigger control", result == commands.MAV_RESULT_ACCEPTED, reason)
        return CommandTriggerControlResponse(success=result == commands.MAV_RESULT_ACCEPTED, result=result)

    def _srv_message_interval(self, req) -> MessageIntervalResponse:
        # The ROS topics' rates are the node's (~telemetry_rate); MAVLink links honour SET_MESSAGE_INTERVAL.
        self._info.log("set_message_interval", f"uav_sim_bridge: set_message_interval id={req.message_id} "
                       f"rate={req.message_rate} accepted; ROS topic rates are fixed by ~telemetry_rate")
        return MessageIntervalResponse(success=True)

    def _srv_stream_rate(self, req) -> StreamRateResponse:
        # Telemetry rates are fixed by ~telemetry_rate; accept the request as PX4 does for unknown streams.
        self._info.log("set_stream_rate", f"uav_sim_bridge: set_stream_rate id={req.stream_id} "
                       f"rate={req.message_rate} on={req.on_off}")
        return StreamRateResponse()
