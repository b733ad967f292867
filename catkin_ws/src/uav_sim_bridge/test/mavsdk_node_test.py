#!/usr/bin/env python3
"""rostest: MAVSDK (PyPI mavsdk 4.x, the C++ library through its Python binding) flies the bridge like PX4 SITL.

What a MAVSDK user writes for PX4: connect on udpin 14540, wait for health, set parameters, arm, start OFFBOARD
right after the first setpoint, a mission with a speed and photos (MAVSDK turns those into DO_CHANGE_SPEED,
gimbal and camera items), return to launch. Every wait is bounded by the wall clock and reports what it saw.
"""
import math
import time
import unittest

import rospy
import rostest
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
from mavsdk.plugins.offboard import Offboard, PositionNedYaw
from mavsdk.plugins.param import Param, ParamError
from mavsdk.plugins.telemetry import Telemetry

CONNECTION = "udpin://127.0.0.1:14540"  # where PX4 SITL's offboard/API link streams


class MavsdkTest(unittest.TestCase):
    mavsdk = None
    system = None

    @classmethod
    def setUpClass(cls):
        cls.mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        cls.mavsdk.add_any_connection(CONNECTION)
        cls.system = cls.mavsdk.first_autopilot(30.0)

    @classmethod
    def tearDownClass(cls):
        cls.mavsdk.destroy()

    def setUp(self):
        self.assertIsNotNone(self.system, f"no autopilot on {CONNECTION} within 30 s")
        self.telemetry = Telemetry(self.system)

    def describe(self):
        pv = self.telemetry.position_velocity_ned()
        p, v = pv.position, pv.velocity
        return (f"mode={self.telemetry.flight_mode()} armed={self.telemetry.armed()} in_air={self.telemetry.in_air()}"
                f" ned=({p.north_m:.2f}, {p.east_m:.2f}, {p.down_m:.2f}) v=({v.north_m_s:.2f}, {v.east_m_s:.2f})")

    def wait_for(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.05)
        self.fail(f"timed out after {timeout:.0f} s waiting for {what}; {self.describe()}")

    def ned(self):
        return self.telemetry.position_velocity_ned().position

    def test_a_flight_written_for_px4(self):
        t = self.telemetry
        self.wait_for(lambda: t.health().is_armable and t.health().is_home_position_ok, 30.0, "health checks")

        param = Param(self.system)
        param.set_param_int("COM_RCL_EXCEPT", 4)
        self.assertEqual(param.get_param_int("COM_RCL_EXCEPT"), 4)
        param.set_param_float("MPC_XY_CRUISE", 6.0)
        self.assertAlmostEqual(param.get_param_float("MPC_XY_CRUISE"), 6.0, places=4)
        with self.assertRaises(ParamError):
            param.set_param_int("NO_SUCH_PARAM", 1)
        self.assertGreater(len(param.get_all_params().int_params), 400)

        action, offboard = Action(self.system), Offboard(self.system)
        action.arm()
        offboard.set_position_ned(PositionNedYaw(0.0, 0.0, -3.0, 0.0))
        offboard.start()  # right after the first setpoint, as MAVSDK's examples do
        offboard.set_position_ned(PositionNedYaw(10.0, 5.0, -4.0, 90.0))
        goal = lambda: math.dist((self.ned().north_m, self.ned().east_m, self.ned().down_m), (10, 5, -4)) < 0.3  # noqa
        self.wait_for(goal, 60.0, "the offboard setpoint (10, 5, -4) NED")
        offboard.stop()

        home = t.home()
        lat0, lon0 = home.latitude_deg, home.longitude_deg

        def at(north, east):
            return (lat0 + math.degrees(north / 6378137.0),
                    lon0 + math.degrees(east / (6378137.0 * math.cos(math.radians(lat0)))))

        items = []
        for north, east in ((10.0, 25.0), (30.0, 25.0)):
            lat, lon = at(north, east)
            items.append(MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=5.0, speed_m_s=3.0,
                                     is_fly_through=True, gimbal_pitch_deg=-90.0, gimbal_yaw_deg=0.0,
                                     camera_action=MissionItem.CameraAction.TAKE_PHOTO, acceptance_radius_m=1.0))
        mission = Mission(self.system)
        mission.set_return_to_launch_after_mission(False)
        mission.upload_mission(MissionPlan(items))
        mission.start_mission()
        speeds = []
        deadline = time.monotonic() + 90.0
        slowed_at = None
        while not mission.is_mission_finished() and time.monotonic() < deadline:
            v = t.position_velocity_ned().velocity
            if mission.mission_progress().current >= 1:  # past the first item and its DO_CHANGE_SPEED ...
                slowed_at = slowed_at or time.monotonic()
                if time.monotonic() - slowed_at > 1.5:  # ... and the braking from MPC_XY_CRUISE (6 m/s)
                    speeds.append(math.hypot(v.north_m_s, v.east_m_s))
            time.sleep(0.1)
        self.assertTrue(mission.is_mission_finished(), f"mission did not finish; {self.describe()}")
        self.assertTrue(speeds and max(speeds) < 3.4, f"DO_CHANGE_SPEED 3 m/s: max {max(speeds or [0]):.2f}")
        p = self.ned()
        self.assertLess(math.hypot(p.north_m - 30.0, p.east_m - 25.0), 1.5, self.describe())

        action.return_to_launch()
        self.wait_for(lambda: not t.in_air() and not t.armed(), 120.0, "RTL landed and disarmed")
        p = self.ned()
        self.assertLess(math.hypot(p.north_m, p.east_m), 1.0, self.describe())


if __name__ == "__main__":
    rospy.init_node("mavsdk_test")
    rostest.rosrun("uav_sim_bridge", "mavsdk", MavsdkTest)
