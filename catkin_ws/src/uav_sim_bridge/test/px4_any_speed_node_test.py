#!/usr/bin/env python3
"""rostest: clients written for PX4 SITL keep their vehicle at rtf 1, 5 and as fast as it goes, on a loaded machine.

Run by px4_any_speed_rtf{1,5,0}.test, each with a CPU hog beside the simulator (``~cpu_hogs`` busy processes,
default 1, started and stopped by this test by PID). The clients are written the way PX4 users write them, nothing
bridge-specific:

* the PX4 user guide's mavros offboard example (rospy.Rate(20) on ROS time, blocking service calls inside the loop,
  set_mode every 5 s until OFFBOARD, then arming every 5 s until armed) reaches and holds 2 m;
* a set-once client (OFFBOARD once, then a setpoint every 50 ms of wall clock from its own thread) keeps OFFBOARD
  for ~flight_s of flight;
* a client that pauses its stream for 2 s of wall clock sees PX4's fallback (POSCTL: COM_OBL_RC_ACT 0) and, when
  it streams again, OFFBOARD by itself (the intended mode stayed OFFBOARD);
* MAVSDK 4.x offboard position and velocity clients that sleep 10 s between setpoints, as MAVSDK's examples do
  (MAVSDK re-sends the last setpoint at 20 Hz of wall clock), finish their paths.

What makes it work at every speed (uav_sim_bridge.pacing): at a fixed factor the loss timeouts are scaled as PX4's
rcS scales them by PX4_SIM_SPEED_FACTOR (``~com_of_loss_t`` is what param get must show); at rtf 0 they run on the
wall clock. Each test is well under a minute of wall clock.
"""
import math
import subprocess
import sys
import threading
import time

import rospy
import rostest
from geometry_msgs.msg import PoseStamped
from mavros_msgs.msg import State
from mavros_msgs.srv import CommandBool, CommandBoolRequest, ParamGet, SetMode, SetModeRequest

from uav_sim_bridge.testing import MavrosTestBase

MAVSDK_URL = "udpin://127.0.0.1:14540"


def start_cpu_hogs(n: int):
    """n busy processes (ours to stop, by PID)."""
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


class Px4AnySpeedTest(MavrosTestBase):
    hogs = []
    mavsdk = None
    system = None

    @classmethod
    def setUpClass(cls):
        cls.hogs = start_cpu_hogs(int(rospy.get_param("~cpu_hogs", 1)))

    @classmethod
    def tearDownClass(cls):
        for hog in cls.hogs:
            hog.kill()
            hog.wait(10.0)
        if cls.mavsdk is not None:
            cls.mavsdk.destroy()

    def setUp(self):
        self._wall0 = time.monotonic()
        super().setUp()
        self.pose_pub = rospy.Publisher("/mavros/setpoint_position/local", PoseStamped, queue_size=10)
        self.reset_world()

    def tearDown(self):
        rospy.loginfo("px4_any_speed: %s: %.1f s wall", self.id().rsplit(".", 1)[-1], time.monotonic() - self._wall0)
        super().tearDown()

    # --- helpers --------------------------------------------------------------------------------------------

    def pose(self, x, y, z):
        sp = PoseStamped()
        sp.header.stamp = rospy.Time.now()
        sp.pose.position.x, sp.pose.position.y, sp.pose.position.z = x, y, z
        sp.pose.orientation.w = 1.0
        return sp

    def wall_stream(self, target, period=0.05):
        """A client thread publishing ``target()`` every ``period`` s of wall clock until the returned Event is set;
        while ``paused`` is set it sends nothing."""
        stop, paused = threading.Event(), threading.Event()

        def loop():
            while not stop.is_set() and not rospy.is_shutdown():
                if not paused.is_set():
                    x, y, z = target()
                    self.pose_pub.publish(self.pose(x, y, z))
                time.sleep(period)
        threading.Thread(target=loop, daemon=True).start()
        return stop, paused

    def near(self, target, box):
        return self.position_error(target) <= box

    # --- mavros ---------------------------------------------------------------------------------------------

    def test_0_loss_timeouts_are_what_px4_sitl_shows_at_this_speed(self):
        value = rospy.ServiceProxy("/mavros/param/get", ParamGet)(param_id="COM_OF_LOSS_T").value.real
        expected = float(rospy.get_param("~com_of_loss_t"))
        self.assertAlmostEqual(value, expected, places=4, msg=f"COM_OF_LOSS_T {value}, PX4 SITL shows {expected}")

    def test_1_user_guide_offboard_example_reaches_and_holds_2_m(self):
        """docs.px4.io "MAVROS Offboard control example (Python)", as written there."""
        current = {"state": State()}
        sub = rospy.Subscriber("/mavros/state", State, lambda m: current.__setitem__("state", m))
        set_mode_client = rospy.ServiceProxy("/mavros/set_mode", SetMode)
        arming_client = rospy.ServiceProxy("/mavros/cmd/arming", CommandBool)
        rate = rospy.Rate(20)
        pose = PoseStamped()
        pose.pose.position.z = 2.0
        for _ in range(100):  # a few setpoints before starting
            self.pose_pub.publish(pose)
            rate.sleep()
        offb = SetModeRequest(custom_mode="OFFBOARD")
        arm = CommandBoolRequest(value=True)
        last_req = rospy.Time.now()
        deadline = time.monotonic() + 45.0
        held_since = None
        try:
            while not rospy.is_shutdown() and time.monotonic() < deadline:
                state = current["state"]
                if state.mode != "OFFBOARD" and rospy.Time.now() - last_req > rospy.Duration(5.0):
                    set_mode_client.call(offb)
                    last_req = rospy.Time.now()
                elif not state.armed and rospy.Time.now() - last_req > rospy.Duration(5.0):
                    arming_client.call(arm)
                    last_req = rospy.Time.now()
                self.pose_pub.publish(pose)
                if state.mode == "OFFBOARD" and state.armed and self.near((0.0, 0.0, 2.0), 0.1):
                    held_since = held_since or rospy.get_time()
                    if rospy.get_time() - held_since >= 5.0:
                        break
                else:
                    held_since = None
                rate.sleep()
        finally:
            sub.unregister()
        self.assertIsNotNone(held_since, f"never held 2 m in OFFBOARD; {self.describe()}")
        self.assertGreaterEqual(rospy.get_time() - held_since, 5.0, f"2 m not held 5 s; {self.describe()}")

    def test_2_set_once_client_keeps_offboard(self):
        flight_s = float(rospy.get_param("~flight_s", 60.0))
        stop, _ = self.wall_stream(lambda: (0.0, 0.0, 2.5))
        try:
            time.sleep(0.5)
            self.set_mode("OFFBOARD")  # once
            self.arm()
            self.wait_for(lambda: self.near((0.0, 0.0, 2.5), 0.2), 30.0, "2.5 m")
            start = rospy.get_time()
            modes = set()
            self.wait_for(lambda: modes.add(self.state.mode) or rospy.get_time() - start >= flight_s,
                          flight_s * 1.2 + 20.0, f"{flight_s} s of flight")
            self.assertEqual(modes, {"OFFBOARD"}, f"left OFFBOARD during {flight_s} s: {modes}; {self.describe()}")
        finally:
            stop.set()

    def test_3_a_paused_stream_sees_the_fallback_and_offboard_comes_back(self):
        stop, paused = self.wall_stream(lambda: (3.0, 0.0, 2.0))
        try:
            time.sleep(0.5)
            self.set_mode("OFFBOARD")
            self.arm()
            self.wait_for(lambda: self.near((3.0, 0.0, 2.0), 0.3), 30.0, "the first point")
            paused.set()
            time.sleep(2.0)  # two loss timeouts of wall clock at any speed
            self.wait_for(lambda: self.state.mode == "POSCTL", 10.0, "PX4's fallback, POSCTL (COM_OBL_RC_ACT 0)")
            self.assertEqual(self.state.system_status, 5, f"MAV_STATE_CRITICAL in a failsafe; {self.describe()}")
            paused.clear()
            self.wait_for(lambda: self.state.mode == "OFFBOARD", 10.0, "OFFBOARD back by itself")
            self.assertTrue(self.state.armed)
        finally:
            stop.set()

    # --- MAVSDK ---------------------------------------------------------------------------------------------

    def _mavsdk(self):
        cls = type(self)
        if cls.system is None:
            from mavsdk import ComponentType, Configuration, Mavsdk
            cls.mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
            cls.mavsdk.add_any_connection(MAVSDK_URL)
            cls.system = cls.mavsdk.first_autopilot(30.0)
        self.assertIsNotNone(cls.system, f"no autopilot on {MAVSDK_URL}")
        from mavsdk.plugins.action import Action
        from mavsdk.plugins.offboard import Offboard
        from mavsdk.plugins.telemetry import Telemetry
        telemetry = Telemetry(cls.system)
        self.wait_for(lambda: telemetry.health().is_armable, 30.0, "MAVSDK: armable")
        return Action(cls.system), Offboard(cls.system), telemetry

    def _ned(self, telemetry):
        p = telemetry.position_velocity_ned().position
        return p.north_m, p.east_m, p.down_m

    def _legs(self, offboard, telemetry, legs, check):
        """Each leg: set it, sleep 10 s of wall clock (MAVSDK keeps sending it), then check where the vehicle is
        (``check(goal, ned at the start, ned now, s of sim time the leg took)``)."""
        for leg, goal in legs:
            start, t0 = self._ned(telemetry), rospy.get_time()
            leg(offboard)
            time.sleep(10.0)
            self.assertTrue(self.state.mode == "OFFBOARD", f"MAVSDK client dropped out of OFFBOARD; {self.describe()}")
            check(goal, start, self._ned(telemetry), rospy.get_time() - t0)

    def test_4_mavsdk_position_client_that_sleeps_finishes_its_path(self):
        from mavsdk.plugins.offboard import PositionNedYaw
        action, offboard, telemetry = self._mavsdk()
        action.arm()
        offboard.set_position_ned(PositionNedYaw(0.0, 0.0, -2.5, 0.0))
        offboard.start()
        path = [(0.0, 0.0, -2.5), (8.0, 6.0, -2.5)]
        legs = [(lambda o, g=g: o.set_position_ned(PositionNedYaw(g[0], g[1], g[2], 0.0)), g) for g in path]

        def check(goal, _start, ned, _sim_s):
            self.assertLess(math.dist(goal, ned), 0.3, f"not at {goal} after 10 s: NED {ned}; {self.describe()}")
        self._legs(offboard, telemetry, legs, check)
        offboard.stop()
        action.land()
        self.wait_for(lambda: not self.state.armed, 60.0, "landed and disarmed")

    def test_5_mavsdk_velocity_client_that_sleeps_finishes_its_path(self):
        from mavsdk.plugins.offboard import VelocityNedYaw
        action, offboard, telemetry = self._mavsdk()
        action.arm()
        offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        offboard.start()
        # slow enough to stay over the 60 m terrain at 13x (10 s of wall clock is 10 s of flight at rtf 1, ~130 s
        # as fast as it goes): each leg must have flown its velocity for the simulated time it lasted
        up = (lambda o: o.set_velocity_ned(VelocityNedYaw(0.0, 0.0, -0.3, 0.0)), (0.0, 0.0, -0.3))
        east = (lambda o: o.set_velocity_ned(VelocityNedYaw(0.0, 0.15, 0.0, 0.0)), (0.0, 0.15, 0.0))

        def check(velocity, start, ned, sim_s):
            moved = [b - a for a, b in zip(start, ned)]
            for axis in range(3):
                want = velocity[axis] * sim_s
                slack = 0.15 * abs(want) + 1.0 + (1.5 if axis == 2 else 0.0)  # the climb starts with a spool-up
                self.assertLess(abs(moved[axis] - want), slack, f"moved {moved} in {sim_s:.1f} s of sim time, "
                                                                f"velocity {velocity}; {self.describe()}")
        self._legs(offboard, telemetry, [up, east], check)
        offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        offboard.stop()
        action.land()
        self.wait_for(lambda: not self.state.armed, 90.0, "landed and disarmed")


if __name__ == "__main__":
    rospy.init_node("px4_any_speed_test")
    rostest.rosrun("uav_sim_bridge", "px4_any_speed", Px4AnySpeedTest)
