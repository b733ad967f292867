"""COMMAND_LONG / COMMAND_INT / SET_MODE, SET_MESSAGE_INTERVAL and the setpoint messages of the MAVLink endpoint.

COMMAND_LONG / COMMAND_INT -> COMMAND_ACK: everything :func:`uav_sim_bridge.fcu.commands.execute_command_long`
    does (arm/disarm incl. force 21196, DO_SET_MODE with PX4 main/sub modes, NAV_TAKEOFF (param7 AMSL,
    NaN = MIS_TAKEOFF_ALT), NAV_LAND, NAV_RETURN_TO_LAUNCH, DO_REPOSITION, DO_CHANGE_SPEED, DO_SET_HOME),
    plus SET_MESSAGE_INTERVAL, REQUEST_MESSAGE,
    REQUEST_AUTOPILOT_CAPABILITIES (-> AUTOPILOT_VERSION), GET_HOME_POSITION and DO_SET_MISSION_CURRENT.
    A command the vehicle refuses gets MAV_RESULT_DENIED plus a STATUSTEXT with the reason; an unknown one
    MAV_RESULT_UNSUPPORTED. Never silence (except for commands addressed to another system/component).
SET_MODE: base_mode with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and a PX4 custom_mode -> COMMAND_ACK for
    MAV_CMD_DO_SET_MODE (as PX4 answers it).
SET_POSITION_TARGET_LOCAL_NED: MAV_FRAME_LOCAL_NED (1) and BODY_NED (8), PX4 v1.16's type_mask rules (see
    :func:`.codec.setpoint_from_local_ned`). What PX4 refuses (other frames, FORCE with an acceleration, an empty
    setpoint) gets PX4's STATUSTEXT; that and non-finite or out-of-range values are dropped and counted
    (``stats['dropped_setpoints']``), the last valid setpoint stays, as on the ROS side.
"""
from __future__ import annotations

import math
from typing import Callable, Sequence, Tuple

from uav_common import frames
from ..fcu import commands, modes
from ..fcu.setpoints import (ATT_IGNORE_ATTITUDE, ATT_THRUST_BODY_SET, IGNORE_AFX, IGNORE_AFY, IGNORE_VX, IGNORE_VY,
                             AttitudeSetpoint, Setpoint, SetpointError, attitude_setpoint_from_target,
                             setpoint_from_global_target)
from .codec import (MAV_CMD_DO_SET_MISSION_CURRENT, MAV_CMD_GET_HOME_POSITION, MAX_SCAN_PERIOD, MIN_STREAM_INTERVAL,
                    Addr, M, setpoint_from_local_ned, swap_bits)
from .transport import Link


class CommandHandlers:
    """Commands and setpoints (a part of MavlinkEndpoint)."""

    # commands -----------------------------------------------------------------------------------------

    def _ack(self, link: Link, addr: Addr, m, command: int, result: int, reason: str = "") -> None:
        self._send(link, M.MAVLink_command_ack_message(command, result, 0, 0, m.get_srcSystem(),
                                                       m.get_srcComponent()), [addr])
        if result != commands.MAV_RESULT_ACCEPTED and reason:
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, reason)

    def _on_command_long(self, link: Link, addr: Addr, m) -> None:
        params = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
        self._command(link, addr, m, int(m.command), params)

    def _on_command_int(self, link: Link, addr: Addr, m) -> None:
        params = commands.command_int_params(self.owner.sim, int(m.frame), (m.param1, m.param2, m.param3, m.param4),
                                             m.x, m.y, m.z)
        self._command(link, addr, m, int(m.command), params)

    def _command(self, link: Link, addr: Addr, m, cmd: int, params: Sequence[float]) -> None:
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

    def _on_set_mode(self, link: Link, addr: Addr, m) -> None:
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

    def _set_message_interval(self, link: Link, msgid_f: float, interval_us: float) -> Tuple[int, str]:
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

    def _on_set_position_target(self, link: Link, addr: Addr, m) -> None:
        self._apply_setpoint(lambda: setpoint_from_local_ned(
            m.type_mask, m.coordinate_frame, (m.x, m.y, m.z), (m.vx, m.vy, m.vz), (m.afx, m.afy, m.afz), m.yaw,
            m.yaw_rate))

    def _on_set_position_target_global(self, link: Link, addr: Addr, m) -> None:
        sim = self.owner.sim

        def convert() -> Setpoint:
            mask = int(m.type_mask)
            for a, b in ((IGNORE_VX, IGNORE_VY), (IGNORE_AFX, IGNORE_AFY)):
                mask = swap_bits(mask, a, b)
            yaw = frames.yaw_ned_to_enu(m.yaw) if math.isfinite(m.yaw) else m.yaw
            with self.owner.lock:
                to_local = sim.global_to_local
                return setpoint_from_global_target(
                    mask, m.coordinate_frame, m.lat_int / 1e7, m.lon_int / 1e7, m.alt,
                    frames.ned_to_enu((m.vx, m.vy, m.vz)), frames.ned_to_enu((m.afx, m.afy, m.afz)), yaw,
                    -m.yaw_rate, to_local)

        self._apply_setpoint(convert)

    def _on_set_attitude_target(self, link: Link, addr: Addr, m) -> None:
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
            if getattr(exc, "px4_text", None):
                with self.owner.lock:
                    self.owner.sim.fc.setpoint_refused(self.owner.sim.time, exc.px4_text)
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

    def _on_manual_control(self, link: Link, addr: Addr, m) -> None:
        """MANUAL_CONTROL (a GCS virtual joystick, PX4's COM_RC_IN_MODE joystick input): x, y, r -1000..1000,
        z 0..1000 (500 = centre); used by POSCTL and ALTCTL."""
        with self.owner.lock:
            ok, reason = self.owner.sim.fc.set_manual_control(m.x / 1000.0, m.y / 1000.0, m.z / 1000.0,
                                                              m.r / 1000.0, self.owner.sim.time)
        if not ok:
            self._count("dropped_setpoints")
            self._warn_throttled("manual", f"uav_sim_bridge: MAVLink MANUAL_CONTROL dropped: {reason}", 2.0)
