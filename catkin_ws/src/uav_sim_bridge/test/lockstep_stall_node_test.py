#!/usr/bin/env python3
"""rostest: a controller that hangs under lockstep costs one gate timeout, not one per frame.

The test answers every frontal frame (as the thesis's control node does) to hover in OFFBOARD, then hangs: the
bridge waits ~lockstep_timeout once, lets frames run free, and the offboard-loss failsafe (COM_OF_LOSS_T of sim
time) follows within seconds of wall clock. The first hang streams setpoints stamped with wall time, which the
bridge refuses (they must neither feed the FCU nor answer a frame); the second sends nothing at all.
"""
import copy
import os
import threading
import time

import rosgraph
import rospy
import rostest
from sensor_msgs.msg import Image

from uav_sim_bridge.testing import MavrosTestBase


HOVER = (0.0, 0.0, 2.5)
COM_OF_LOSS_T = 1.0  # s sim, PX4's default
FRAME = 0.1  # s sim, the frontal camera's period
MAX_WALL_TO_FAILSAFE = 20.0  # s: lockstep_timeout (5 s) once, then the failsafe at the simulation's own pace
BRIDGE = "/uav_sim_bridge"


class LockstepStallTest(MavrosTestBase):
    def setUp(self):
        super().setUp()
        self.answering = False
        self.frame_sub = rospy.Subscriber("/depth_camera_frontal/rgb/image_raw", Image, self.on_frame, queue_size=5,
                                          tcp_nodelay=True)
        self.set_position_target(*HOVER)

    def tearDown(self):
        self.answering = False
        self.frame_sub.unregister()
        super().tearDown()

    def on_frame(self, img: Image) -> None:
        """Answer the frame: the hover setpoint stamped with the frame's time."""
        if self.answering:
            self.setpoint_pub.publish(self.stamped(img.header.stamp))

    def stamped(self, stamp: rospy.Time):
        """A copy of the hover setpoint with this stamp (two threads publish it)."""
        sp = copy.deepcopy(self.setpoint)
        sp.header.stamp = stamp
        return sp

    def hover_in_offboard(self) -> None:
        self.answering = True
        self.sim_sleep(1.0)
        self.set_mode("OFFBOARD")
        if not self.state.armed:
            self.arm(True)
        self.wait_hold(HOVER, 0.3, 0.3, 120.0)

    def hang_until_failsafe(self, what: str) -> float:
        """Stop answering; the wall seconds until the failsafe left OFFBOARD (asserting the mode and sim time)."""
        t_sim = rospy.get_time()
        start = time.monotonic()
        self.answering = False
        self.wait_for(lambda: self.state.mode != "OFFBOARD", 60.0, f"offboard-loss failsafe ({what})")
        wall = time.monotonic() - start
        sim = self.state.header.stamp.to_sec() - t_sim
        rospy.loginfo("lockstep_stall: %s: failsafe to %s after %.1f s wall, %.2f s sim", what, self.state.mode,
                      wall, sim)
        self.assertEqual(self.state.mode, "POSCTL", self.describe())  # v1.16 COM_OBL_RC_ACT 0: Position
        self.assertLess(wall, MAX_WALL_TO_FAILSAFE, f"{what}: {wall:.1f} s wall to the failsafe; {self.describe()}")
        self.assertLessEqual(sim, COM_OF_LOSS_T + 5 * FRAME, f"{what}: {sim:.2f} s sim; {self.describe()}")
        return wall

    def test_hung_controller_reaches_the_failsafe_in_seconds(self):
        self.assertEqual(rospy.get_param(f"{BRIDGE}/lockstep_timeouts"), 0)
        self.hover_in_offboard()
        self.assertEqual(rospy.get_param(f"{BRIDGE}/lockstep_timeouts"), 0, "timeouts while answering every frame")

        stop = threading.Event()

        def wall_clock_stream() -> None:  # a node on wall time while the simulator publishes /clock
            while not stop.is_set():
                self.setpoint_pub.publish(self.stamped(rospy.Time.from_sec(time.time())))
                time.sleep(0.05)

        streamer = threading.Thread(target=wall_clock_stream, daemon=True)
        streamer.start()
        try:
            self.hang_until_failsafe("hang, wall-stamped stream")
        finally:
            stop.set()
            streamer.join(timeout=5.0)
        self.assertEqual(rospy.get_param(f"{BRIDGE}/lockstep_timeouts"), 1, "one timeout per hang")
        self.assertGreaterEqual(rospy.get_param(f"{BRIDGE}/lockstep_setpoints_ahead", 0), 1)
        self.assertLessEqual(self.position_error(HOVER), 0.5, f"did not hold after the failsafe; {self.describe()}")

        self.hover_in_offboard()  # a fresh answer re-arms the gate
        self.hang_until_failsafe("hang, silence")
        self.assertEqual(rospy.get_param(f"{BRIDGE}/lockstep_timeouts"), 2, "one timeout per hang")

    def test_nodes_of_the_launch_file_listen_on_loopback(self):
        """The launch file's <env ROS_IP>: loopback unless this shell set ROS_HOSTNAME or ROS_IP."""
        expected = os.environ.get("ROS_HOSTNAME") or os.environ.get("ROS_IP") or "127.0.0.1"
        uri = rosgraph.Master("/lockstep_stall_test").lookupNode(BRIDGE)
        self.assertTrue(uri.startswith(f"http://{expected}:"), uri)


if __name__ == "__main__":
    rospy.init_node("lockstep_stall_test")
    rostest.rosrun("uav_sim_bridge", "lockstep_stall", LockstepStallTest)
