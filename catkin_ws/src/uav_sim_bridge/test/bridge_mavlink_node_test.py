#!/usr/bin/env python3
"""rostest: one flight commanded half over mavros names and half over MAVLink: one vehicle, one mode.

mavros side: setpoint stream, OFFBOARD, arming, param/get. MAVLink side (pymavlink on the bridge's offboard/API
link, which streams to ~mavlink_port): DO_SET_MODE AUTO.LOITER, PARAM_SET, a refused disarm, NAV_LAND. Each side
sees what the other commanded, and LOCAL_POSITION_NED matches /mavros/local_position/pose (ENU <-> NED).
"""
import bisect
import math
import os
import time
from collections import deque

os.environ.setdefault("MAVLINK20", "1")  # before pymavlink.mavutil picks its dialect

import rospy  # noqa: E402
import rostest  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from mavros_msgs.msg import ExtendedState  # noqa: E402

from uav_common import frames  # noqa: E402
from uav_sim_bridge.fcu import modes as px4_modes  # noqa: E402
from uav_sim_bridge.mavlink import decode_param  # noqa: E402
from uav_sim_bridge.testing import MavlinkGcs, MavrosTestBase  # noqa: E402

ON_GROUND = ExtendedState.LANDED_STATE_ON_GROUND
MAV_RESULT_ACCEPTED, MAV_RESULT_TEMPORARILY_REJECTED, MAV_RESULT_DENIED = 0, 1, 2


class BridgeMavlinkTest(MavrosTestBase):
    def setUp(self):
        super().setUp()
        self.reset_world()
        self.poses = deque(maxlen=4000)  # (stamp s, ENU position) from /mavros/local_position/pose
        self._pose_sub = rospy.Subscriber("/mavros/local_position/pose", PoseStamped, self._on_pose)
        self.mav = MavlinkGcs(int(rospy.get_param("~mavlink_port", 24540)))
        # the vehicle's heartbeat (1 Hz wall) tells pymavlink where it is; from then on we can talk to it
        self.mav.wait(lambda: self.mav.latest.get("HEARTBEAT"), 20.0, "the vehicle's HEARTBEAT")

    def tearDown(self):
        self._pose_sub.unregister()
        self.mav.close()
        super().tearDown()

    def _on_pose(self, msg):
        p = msg.pose.position
        self.poses.append((msg.header.stamp.to_sec(), (p.x, p.y, p.z)))

    def matched_position_errors(self, max_dt: float):
        """|LOCAL_POSITION_NED - pose (ENU->NED)| for every MAVLink sample with a ROS pose within max_dt s."""
        poses = sorted(self.poses)
        stamps = [s for s, _ in poses]
        errors = []
        with self.mav.lock:
            samples = list(self.mav.local_positions)
        for m in samples:
            t = m.time_boot_ms / 1000.0  # sim time, truncated to ms
            i = bisect.bisect_left(stamps, t - 0.001)
            best = None
            for j in (i - 1, i, i + 1):
                if 0 <= j < len(stamps) and (best is None or abs(stamps[j] - t) < abs(stamps[best] - t)):
                    best = j
            if best is None or abs(stamps[best] - t) > max_dt:
                continue
            ned = frames.enu_to_ned(poses[best][1])
            errors.append(max(abs(m.x - ned[0]), abs(m.y - ned[1]), abs(m.z - ned[2])))
        return errors

    def test_half_mavros_half_mavlink(self):
        self.assertEqual(self.mav.mode(), self.state.mode, self.describe())  # AUTO.LOITER on both sides
        self.assertFalse(self.mav.armed())

        # mavros: setpoint stream, OFFBOARD, arm -> MAVLink's heartbeat follows
        target = (1.0, 2.0, 3.0)
        self.set_position_target(*target)
        self.start_stream(20.0)
        self.sim_sleep(1.0)
        self.set_mode("OFFBOARD")
        self.arm(True)
        self.mav.wait(lambda: self.mav.mode() == "OFFBOARD" and self.mav.armed(), 10.0, "OFFBOARD + armed heartbeat")
        self.wait_hold(target, 0.1, 0.1, 90.0)
        with self.mav.lock:
            self.mav.local_positions.clear()
        self.sim_sleep(2.0)

        # LOCAL_POSITION_NED is /mavros/local_position/pose in NED: in the hover, against the ROS pose of the
        # nearest telemetry step (50 Hz sim; the vehicle moves < 0.1 m/s)
        errors = self.matched_position_errors(max_dt=0.021)
        self.assertGreaterEqual(len(errors), 3, "too few MAVLink LOCAL_POSITION_NED samples in the hover")
        self.assertLess(max(errors), 0.1, f"LOCAL_POSITION_NED vs pose: max error {max(errors):.3f} m")
        rospy.loginfo("bridge_mavlink: hover: %d LOCAL_POSITION_NED samples, max error %.2e m", len(errors),
                      max(errors))
        lpn = self.mav.get("LOCAL_POSITION_NED")
        ned = frames.enu_to_ned(target)
        self.assertLess(max(abs(lpn.x - ned[0]), abs(lpn.y - ned[1]), abs(lpn.z - ned[2])), 0.1,
                        f"LOCAL_POSITION_NED {lpn} not at the mavros setpoint {target} (NED {ned})")

        # MAVLink: a parameter set there is what mavros' param/get returns
        with self.mav.lock:
            self.mav.params.clear()
        self.mav.conn.mav.param_set_send(1, 1, b"MPC_LAND_SPEED", 0.9, 9)
        echo = self.mav.wait(lambda: next((p for p in self.mav.params if p.param_id == "MPC_LAND_SPEED"), None),
                             10.0, "PARAM_VALUE echo")
        self.assertAlmostEqual(decode_param(echo.param_value, echo.param_type), 0.9, places=5)
        got = self.param_get_srv(param_id="MPC_LAND_SPEED")
        self.assertTrue(got.success)
        self.assertAlmostEqual(got.value.real, 0.9, places=5)

        # MAVLink refuses what the vehicle refuses, and the mavros side does not move
        self.assertEqual(self.mav.command(400, 0.0), MAV_RESULT_TEMPORARILY_REJECTED)  # disarm in the air
        self.assertEqual(self.mav.command(176, 1, 99, 0), MAV_RESULT_DENIED)  # unknown mode
        self.assertTrue(self.state.armed and self.state.mode == "OFFBOARD", self.describe())

        # MAVLink: DO_SET_MODE AUTO.LOITER -> /mavros/state follows; the vehicle holds where it is
        self.assertEqual(self.mav.command(176, 1, px4_modes.MAIN_AUTO, px4_modes.SUB_AUTO_LOITER),
                         MAV_RESULT_ACCEPTED)
        self.wait_for(lambda: self.state.mode == "AUTO.LOITER", 10.0, "/mavros/state mode AUTO.LOITER")
        self.stop_stream()
        self.sim_sleep(2.0)
        time.sleep(1.5)  # at rtf 4 COM_OF_LOSS_T is 4 s of sim time (PX4_SIM_SPEED_FACTOR 4): 1 s of wall
        self.assertEqual(self.mav.mode(), "AUTO.LOITER")
        self.assertLessEqual(self.position_error(target), 0.3, self.describe())

        # the FCU refuses OFFBOARD now that nobody streams (mavros sends it; the mode stays): one mode on both sides
        self.set_mode("OFFBOARD", expect=False)
        self.assertEqual(self.mav.mode(), "AUTO.LOITER")

        # MAVLink: NAV_LAND -> AUTO.LAND on /mavros/state, ON_GROUND on /mavros/extended_state and MAVLink
        self.assertEqual(self.mav.command(21), MAV_RESULT_ACCEPTED)
        self.wait_for(lambda: self.state.mode == "AUTO.LAND", 10.0, "/mavros/state mode AUTO.LAND")
        self.wait_for(lambda: self.extended_state.landed_state == ON_GROUND, 120.0,
                      "landed_state ON_GROUND on /mavros/extended_state")
        self.mav.wait(lambda: self.mav.latest.get("EXTENDED_SYS_STATE")
                      and self.mav.latest["EXTENDED_SYS_STATE"].landed_state == ON_GROUND, 10.0,
                      "EXTENDED_SYS_STATE ON_GROUND")
        self.wait_for(lambda: not self.state.armed, 60.0, "auto-disarm after landing")
        self.mav.wait(lambda: not self.mav.armed(), 10.0, "disarmed heartbeat")
        # ... and through the descent, sample for sample where both come from the same sim step
        errors = self.matched_position_errors(max_dt=0.0015)
        self.assertGreaterEqual(len(errors), 1, "no MAVLink sample at the sim step of a ROS pose")
        self.assertLess(max(errors), 0.1, f"LOCAL_POSITION_NED vs pose in the descent: {max(errors):.3f} m")
        rospy.loginfo("bridge_mavlink: same-step samples: %d, max error %.2e m", len(errors), max(errors))
        p = self.pose.pose.position
        self.assertLess(math.hypot(p.x - target[0], p.y - target[1]), 0.5, f"landed away; {self.describe()}")


if __name__ == "__main__":
    rospy.init_node("bridge_mavlink_test")
    rostest.rosrun("uav_sim_bridge", "bridge_mavlink", BridgeMavlinkTest)
