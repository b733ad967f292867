"""The streamed MAVLink messages, built from the simulator's state the way PX4 fills them (sim time stamps).
"""
from __future__ import annotations

import math
from typing import Callable, Dict, Tuple

from uav_common import frames
from .codec import CAPABILITIES, FLIGHT_SW_VERSION, INT16_MAX, SENSORS_PX4, UINT16_MAX, M, clamp_int, time_boot_ms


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


class StreamBuilders:
    """Builders of the streamed messages (a part of MavlinkEndpoint: self.owner is its owner)."""

    def _battery_fraction(self) -> float:
        # The ROS node's battery model (SimNode._battery, drains while armed); full without one.
        return float(getattr(self.owner, "_battery", 1.0))

    def _heartbeat(self):
        base, custom, status = self.owner.sim.fc.heartbeat(self.owner.sim.time)
        return M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, base, custom, status, 3)

    def _autopilot_version(self):
        return M.MAVLink_autopilot_version_message(CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8,
                                                   [0] * 8, 0, 0, 0x5349_4D00_0000_0001, [0] * 18)

    def _msg_sys_status(self):
        b = self._battery_fraction()
        return M.MAVLink_sys_status_message(SENSORS_PX4, SENSORS_PX4, SENSORS_PX4, 250,
                                            clamp_int((10.5 + 2.1 * b) * 1000.0, 0, UINT16_MAX - 1), -1,
                                            clamp_int(100.0 * b, 0, 100), 0, 0, 0, 0, 0, 0)

    def _attitude_ned(self, est):
        q = frames.quat_enu_flu_to_ned_frd(est.orientation)
        return q, frames.flu_to_frd(est.angular_velocity)

    def _msg_attitude(self):
        sim = self.owner.sim
        est = sim.estimated_state()
        q, w = self._attitude_ned(est)
        roll, pitch, yaw = frames.euler_from_quat(q)
        return M.MAVLink_attitude_message(time_boot_ms(sim.time), roll, pitch, yaw, w[0], w[1], w[2])

    def _msg_attitude_quaternion(self):
        sim = self.owner.sim
        est = sim.estimated_state()
        q, w = self._attitude_ned(est)
        return M.MAVLink_attitude_quaternion_message(time_boot_ms(sim.time), q[3], q[0], q[1], q[2],
                                                     w[0], w[1], w[2], [0.0, 0.0, 0.0, 0.0])

    def _msg_local_position_ned(self):
        sim = self.owner.sim
        est = sim.estimated_state()
        p = frames.enu_to_ned(est.position)
        v = frames.enu_to_ned(est.velocity)
        return M.MAVLink_local_position_ned_message(time_boot_ms(sim.time), p[0], p[1], p[2], v[0], v[1], v[2])

    def _msg_global_position_int(self):
        sim = self.owner.sim
        est = sim.estimated_state()
        home = sim.fc.home or (0.0, 0.0, 0.0)
        lat, lon, alt = sim.geodetic(est.position)
        v = frames.enu_to_ned(est.velocity)
        hdg = math.degrees(frames.yaw_enu_to_ned(frames.yaw_of(est.orientation))) % 360.0
        return M.MAVLink_global_position_int_message(
            time_boot_ms(sim.time), clamp_int(lat * 1e7, -900000000, 900000000),
            clamp_int(lon * 1e7, -1800000000, 1800000000), clamp_int(alt * 1000.0, -2 ** 31, 2 ** 31 - 1),
            clamp_int((est.position[2] - home[2]) * 1000.0, -2 ** 31, 2 ** 31 - 1),
            clamp_int(v[0] * 100.0, -INT16_MAX, INT16_MAX), clamp_int(v[1] * 100.0, -INT16_MAX, INT16_MAX),
            clamp_int(v[2] * 100.0, -INT16_MAX, INT16_MAX), clamp_int(hdg * 100.0, 0, 35999))

    def _msg_gps_raw_int(self):
        sim = self.owner.sim
        est = sim.estimated_state()
        lat, lon, alt = sim.geodetic(est.position)
        v = frames.enu_to_ned(est.velocity)
        speed = math.hypot(v[0], v[1])
        cog = math.degrees(math.atan2(v[1], v[0])) % 360.0 if speed > 0.1 else 0.0
        h_acc = max(0.3, 2.0 * sim.config.gps_noise_sigma)
        alt_mm = clamp_int(alt * 1000.0, -2 ** 31, 2 ** 31 - 1)
        return M.MAVLink_gps_raw_int_message(
            int(sim.time * 1e6), M.GPS_FIX_TYPE_3D_FIX, clamp_int(lat * 1e7, -900000000, 900000000),
            clamp_int(lon * 1e7, -1800000000, 1800000000), alt_mm, 80, 120,
            clamp_int(speed * 100.0, 0, UINT16_MAX - 1), clamp_int(cog * 100.0, 0, 35999), 12,
            alt_mm, clamp_int(h_acc * 1000.0, 0, 2 ** 32 - 1), 500, 100, 0, 0)

    def _msg_home_position(self):
        sim = self.owner.sim
        home = sim.fc.home or (0.0, 0.0, 0.0)
        lat, lon, alt = sim.geodetic(home)
        h = frames.enu_to_ned(home)
        return M.MAVLink_home_position_message(
            clamp_int(lat * 1e7, -900000000, 900000000), clamp_int(lon * 1e7, -1800000000, 1800000000),
            clamp_int(alt * 1000.0, -2 ** 31, 2 ** 31 - 1), h[0], h[1], h[2], [1.0, 0.0, 0.0, 0.0],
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
        cell_mv = clamp_int((10.5 + 2.1 * b) * 1000.0 / 3.0, 0, UINT16_MAX - 1)
        voltages = [cell_mv] * 3 + [UINT16_MAX] * 7
        return M.MAVLink_battery_status_message(0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO, INT16_MAX,
                                                voltages, -1, -1, -1, clamp_int(100.0 * b, 0, 100), 0,
                                                M.MAV_BATTERY_CHARGE_STATE_OK, [0, 0, 0, 0], 0, 0)

    def _msg_mission_current(self):
        fc = self.owner.sim.fc
        count = len(fc.mission_items)
        return M.MAVLink_mission_current_message(max(fc.mission_seq, 0), count, 0, 0)




BUILDERS: Dict[int, Callable] = {
    M.MAVLINK_MSG_ID_SYS_STATUS: StreamBuilders._msg_sys_status,
    M.MAVLINK_MSG_ID_ATTITUDE: StreamBuilders._msg_attitude,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: StreamBuilders._msg_attitude_quaternion,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: StreamBuilders._msg_local_position_ned,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: StreamBuilders._msg_global_position_int,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: StreamBuilders._msg_gps_raw_int,
    M.MAVLINK_MSG_ID_HOME_POSITION: StreamBuilders._msg_home_position,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: StreamBuilders._msg_extended_sys_state,
    M.MAVLINK_MSG_ID_ALTITUDE: StreamBuilders._msg_altitude,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: StreamBuilders._msg_battery_status,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: StreamBuilders._msg_mission_current,
}
